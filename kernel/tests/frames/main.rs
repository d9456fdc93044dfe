//! The frame codec (`dswmpc_kernel::frames`): round trips, golden byte layouts,
//! integrity (CRC, lengths, padding, floats, ids), dispatch through `Frame`,
//! counter and tick verdicts, and the fuzz property on random input.

use dswmpc_kernel::frames::*;
use dswmpc_kernel::tables::{PlantTable, SubsystemTable, TablesDigest};
use proptest::prelude::*;

mod dbc;
mod dispatch;
mod golden;
mod integrity;
mod props;
mod roundtrip;
mod seeds;
mod verdicts;

use golden::*;

// ---------------------------------------------------------------------------
// An independent CRC (bitwise, from the catalogue parameters) and helpers

fn crc8_autosar(data: &[u8]) -> u8 {
    let mut c: u8 = 0xFF;
    for &b in data {
        c ^= b;
        for _ in 0..8 {
            c = if c & 0x80 != 0 {
                (c << 1) ^ 0x2F
            } else {
                c << 1
            };
        }
    }
    c ^ 0xFF
}

fn crc16_ibm3740(data: &[u8]) -> u16 {
    let mut c: u16 = 0xFFFF;
    for &b in data {
        c ^= u16::from(b) << 8;
        for _ in 0..8 {
            c = if c & 0x8000 != 0 {
                (c << 1) ^ 0x1021
            } else {
                c << 1
            };
        }
    }
    c
}

/// Rewrite the CRC of a payload (after a deliberate change) as the spec says:
/// classic (<= 8 bytes) CRC-8 in the last byte, else CRC-16 LE in the last two,
/// over the id (2 bytes LE) and every byte before the CRC.
fn reseal(id: u16, p: &mut [u8]) {
    let n = p.len();
    let mut input = id.to_le_bytes().to_vec();
    if n <= 8 {
        input.extend_from_slice(&p[..n - 1]);
        p[n - 1] = crc8_autosar(&input);
    } else {
        input.extend_from_slice(&p[..n - 2]);
        p[n - 2..].copy_from_slice(&crc16_ibm3740(&input).to_le_bytes());
    }
}

fn enc<F: Fn(&mut [u8; 64]) -> Result<usize, FrameError>>(f: F) -> Vec<u8> {
    let mut buf = [0xAAu8; 64];
    let n = f(&mut buf).expect("encode");
    assert!(
        buf[n..].iter().all(|&b| b == 0),
        "bytes past the payload zeroed"
    );
    buf[..n].to_vec()
}

const PAPER: Dims = Dims { nx: 2, nu: 1 };
