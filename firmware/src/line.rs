//! A fixed-capacity output line and number formatting without `core::fmt`:
//! `core::fmt`'s float formatting keeps panic paths in the image, and the
//! panic-free link (`--features panic-never`) must hold for the whole firmware.
//! Nothing here can panic: bytes past the capacity are dropped (and flagged).

/// Capacity of one line in bytes.
pub const CAPACITY: usize = 192;

pub struct Line {
    buf: [u8; CAPACITY],
    len: usize,
    /// True if something did not fit.
    pub truncated: bool,
}

impl Line {
    pub const fn new() -> Self {
        Line {
            buf: [0; CAPACITY],
            len: 0,
            truncated: false,
        }
    }

    pub fn clear(&mut self) {
        self.len = 0;
        self.truncated = false;
    }

    pub fn as_bytes(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }

    pub fn byte(&mut self, b: u8) -> &mut Self {
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = b;
                self.len = self.len.saturating_add(1);
            }
            None => self.truncated = true,
        }
        self
    }

    pub fn str(&mut self, s: &str) -> &mut Self {
        for &b in s.as_bytes() {
            self.byte(b);
        }
        self
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        // at most 10 decimal digits, written backwards
        let mut digits = [0u8; 10];
        let mut n = 0usize;
        let mut v = v;
        for d in digits.iter_mut() {
            *d = b'0' + (v % 10) as u8;
            v /= 10;
            n += 1;
            if v == 0 {
                break;
            }
        }
        for &d in digits.iter().take(n).rev() {
            self.byte(d);
        }
        self
    }

    /// Fixed point with six decimals (`-0.123456`); `nan`, `inf`, `-inf`; values
    /// of magnitude 1e9 or more print as `>1e9` (or `<-1e9`).
    pub fn f32(&mut self, v: f32) -> &mut Self {
        if v.is_nan() {
            return self.str("nan");
        }
        if v < 0.0 {
            self.byte(b'-');
        }
        let a = if v < 0.0 { -v } else { v };
        if a == f32::INFINITY {
            return self.str("inf");
        }
        if a >= 1e9 {
            return self.str(">1e9");
        }
        // the integer part and the fraction are exact in f32 (below 2^24 the
        // subtraction is exact, above it the fraction is zero); the scaled
        // fraction is rounded to the nearest millionth
        let mut ip = a as u32;
        let mut frac = ((a - ip as f32) * 1e6 + 0.5) as u32;
        if frac >= 1_000_000 {
            ip = ip.saturating_add(1);
            frac -= 1_000_000;
        }
        self.u32(ip).byte(b'.');
        let mut p = 100_000u32;
        while p > 0 {
            self.byte(b'0' + ((frac / p) % 10) as u8);
            p /= 10;
        }
        self
    }

    /// Comma-separated floats.
    pub fn f32s(&mut self, v: &[f32]) -> &mut Self {
        for (k, x) in v.iter().enumerate() {
            if k > 0 {
                self.byte(b',');
            }
            self.f32(*x);
        }
        self
    }
}
