//! Feeds arbitrary (id, payload) into every decoder of the frame codec.
//!
//! Input: a CAN id (2 bytes, little-endian) followed by the payload. The body is
//! `dswmpc_kernel::frames::fuzz_decode`, which the kernel's proptests also run
//! on stable: no decoder may panic, and every accepted frame must re-encode to
//! the same id and bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(failure) = dswmpc_kernel::frames::fuzz_decode(data) {
        panic!("{failure:?} on input {data:02x?}");
    }
});
