//! A stack guard for the images: the stack gets a fixed reserve at the
//! bottom of RAM (memory.x's `STACK` region, `_stack_end` its lowest
//! address), so that it grows down towards the end of RAM instead of into
//! the statics, and an MPU region without access covers the addresses just
//! below it, so that an overflow faults.
//!
//! ```ignore
//! let mut cp = cortex_m::Peripherals::take().unwrap();
//! dswmpc_stack_guard::guard_below(&mut cp.MPU, 15)?; // 32 KiB below the reserve
//! ```
//!
//! A fault while the stack is gone cannot be stacked, so the core locks up
//! (a debugger or a watchdog sees it); what it cannot do is run on with its
//! statics overwritten.
#![no_std]

use cortex_m::peripheral::MPU;

extern "C" {
    static _stack_end: u32;
    static _stack_start: u32;
}

/// The stack reserve of memory.x: [_stack_end, _stack_start).
pub fn reserve() -> (usize, usize) {
    (
        &raw const _stack_end as usize,
        &raw const _stack_start as usize,
    )
}

/// Why the guard could not be set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GuardError {
    /// The size is outside the MPU's 32 B to 4 GiB (2^5 to 2^32).
    Size,
    /// The reserve does not start on a multiple of the guard's size (the
    /// MPU's regions are aligned to their size), or less than one size above
    /// address 0.
    Placement,
}

/// Set MPU region 0 to no access, never executable, for the 2^`size_log2`
/// bytes below the stack reserve, and enable the MPU with the default map
/// for every other address (PRIVDEFENA).
pub fn guard_below(mpu: &mut MPU, size_log2: u32) -> Result<(), GuardError> {
    if !(5..=32).contains(&size_log2) {
        return Err(GuardError::Size);
    }
    let (lo, _) = reserve();
    let size = 1u64 << size_log2;
    let lo = lo as u64;
    if !lo.is_multiple_of(size) || lo < size {
        return Err(GuardError::Placement);
    }
    // RASR: XN (bit 28), AP = 0b000 (no access), SIZE field = log2 - 1, ENABLE
    let rasr = (1 << 28) | ((size_log2 - 1) << 1) | 1;
    // SAFETY: region 0 is not used otherwise; the default map stays in force
    // for every other address (PRIVDEFENA), and nothing runs from the guard.
    unsafe {
        mpu.rnr.write(0);
        mpu.rbar.write((lo - size) as u32);
        mpu.rasr.write(rasr);
        mpu.ctrl.write((1 << 2) | 1); // PRIVDEFENA | ENABLE
    }
    cortex_m::asm::dsb();
    cortex_m::asm::isb();
    Ok(())
}
