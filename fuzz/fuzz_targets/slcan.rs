//! Feeds arbitrary bytes, as a serial line would bring them, into the SLCAN
//! decoder. The body is `dswmpc_slcan::fuzz_decode`, which the crate's
//! proptests also run on stable: no panic, one result per line end, and
//! every decoded frame and known command re-encodes to the same message.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(failure) = dswmpc_slcan::fuzz_decode(data) {
        panic!("{failure:?} on input {data:02x?}");
    }
});
