//! The recording's wire format (host-sim/src/trace.rs, `Recording`): postcard's
//! encoding (varint integers and lengths, little-endian f32, one byte for a
//! u8, a bool and an Option's tag), read in place, without allocation, and
//! checked against the tables the image is built for. Nothing here can
//! panic: every read is bounds-checked and a bad byte is an error.
#![forbid(unsafe_code)]

use super::{Output, M};
use dswmpc_tables::PLANT_F32;

/// The recording's magic and format version (host-sim/src/trace.rs).
const MAGIC: &[u8; 4] = b"DSWR";
const VERSION: u8 = 1;

/// Why the recording cannot be read.
#[derive(Clone, Copy)]
pub(super) struct Bad(pub(super) &'static str);

pub(super) struct Reader<'a> {
    pub(super) buf: &'a [u8],
    pub(super) pos: usize,
}

impl<'a> Reader<'a> {
    pub(super) fn u8(&mut self) -> Result<u8, Bad> {
        let b = *self.buf.get(self.pos).ok_or(Bad("truncated"))?;
        self.pos += 1;
        Ok(b)
    }

    /// A varint of at most 32 bits (postcard's u16 and u32, lengths, enum tags).
    pub(super) fn varint(&mut self) -> Result<u32, Bad> {
        let mut v: u32 = 0;
        for k in 0..5u32 {
            let b = self.u8()?;
            let low = u32::from(b & 0x7f);
            if k == 4 && low > 0x0f {
                return Err(Bad("varint overflow"));
            }
            v |= low << (7 * k);
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(Bad("varint overflow"))
    }

    pub(super) fn u16(&mut self) -> Result<u16, Bad> {
        u16::try_from(self.varint()?).map_err(|_| Bad("u16 out of range"))
    }

    pub(super) fn bool(&mut self) -> Result<bool, Bad> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(Bad("bad bool")),
        }
    }

    pub(super) fn take(&mut self, n: usize) -> Result<&'a [u8], Bad> {
        let end = self.pos.checked_add(n).ok_or(Bad("truncated"))?;
        let s = self.buf.get(self.pos..end).ok_or(Bad("truncated"))?;
        self.pos = end;
        Ok(s)
    }

    /// A length-prefixed byte string (`Vec<u8>`, `String`).
    pub(super) fn bytes(&mut self) -> Result<&'a [u8], Bad> {
        let n = self.varint()? as usize;
        self.take(n)
    }

    pub(super) fn f32(&mut self) -> Result<f32, Bad> {
        let b = self.take(4)?;
        match b {
            [a, b, c, d] => Ok(f32::from_le_bytes([*a, *b, *c, *d])),
            _ => Err(Bad("truncated")),
        }
    }

    /// A `Vec<f32>` compared with `want`: false if its length or any bit differs.
    pub(super) fn f32s_equal(&mut self, want: &[f32]) -> Result<bool, Bad> {
        let n = self.varint()? as usize;
        let mut equal = n == want.len();
        for k in 0..n {
            let v = self.f32()?;
            equal &= want.get(k).is_some_and(|w| w.to_bits() == v.to_bits());
        }
        Ok(equal)
    }

    pub(super) fn done(&self) -> bool {
        self.pos == self.buf.len()
    }
}

/// The recording's header (host-sim/src/trace.rs, `Recording` up to `events`).
pub(super) struct Header<'a> {
    pub(super) spec: &'a [u8],
    pub(super) ticks: u32,
    pub(super) steps: u32,
    pub(super) switches: u32,
    pub(super) replans: u32,
    pub(super) fallbacks: u32,
    pub(super) lost: u32,
    pub(super) events: u32,
}

/// Read the header and check it is for these tables.
pub(super) fn header<'a>(r: &mut Reader<'a>) -> Result<Header<'a>, Bad> {
    if r.take(4)? != MAGIC {
        return Err(Bad("not a recording (magic)"));
    }
    if r.u8()? != VERSION {
        return Err(Bad("recording format version"));
    }
    let spec = r.bytes()?;
    if spec != PLANT_F32.name.as_bytes() {
        return Err(Bad("recorded for another plant than these tables"));
    }
    if usize::from(r.u8()?) != PLANT_F32.horizon {
        return Err(Bad("horizon differs from the tables'"));
    }
    if r.varint()? as usize != M {
        return Err(Bad("subsystem count differs from the tables'"));
    }
    for s in PLANT_F32.subsystems.iter() {
        let (nx, nu) = (usize::from(r.u8()?), usize::from(r.u8()?));
        if nx != s.nx || nu != s.nu {
            return Err(Bad("subsystem dimensions differ from the tables'"));
        }
    }
    Ok(Header {
        ticks: r.varint()?,
        steps: r.varint()?,
        switches: r.varint()?,
        replans: r.varint()?,
        fallbacks: r.varint()?,
        lost: r.varint()?,
        events: r.varint()?,
        spec,
    })
}

/// Compare the recorded step (after its Option tag) with the node's output;
/// the record is read whole either way.
pub(super) fn step_equal(
    r: &mut Reader,
    out: Option<&Output>,
    nx: usize,
    nu: usize,
) -> Result<bool, Bad> {
    let status = r.u8()?;
    let qp = r.u8()?;
    let iterations = r.u16()?;
    let ref_tick = r.varint()?;
    let mode = r.u8()?;
    let dwell = r.u8()?;
    let Some(o) = out else {
        // nothing to compare with: skip the vectors
        for _ in 0..4 {
            let n = r.varint()? as usize;
            r.take(n.checked_mul(4).ok_or(Bad("truncated"))?)?;
        }
        return Ok(false);
    };
    let mut equal = status == o.status as u8
        && qp == o.qp.status as u8
        && iterations == o.qp.iterations
        && ref_tick == o.ref_tick
        && mode == o.mode
        && dwell == o.dwell;
    equal &= r.f32s_equal(o.u.get(..nu).unwrap_or(&[]))?;
    equal &= r.f32s_equal(o.x_ref.get(..nx).unwrap_or(&[]))?;
    equal &= r.f32s_equal(o.u_ref.get(..nu).unwrap_or(&[]))?;
    equal &= r.f32s_equal(o.x_nominal.get(..nx).unwrap_or(&[]))?;
    Ok(equal)
}
