//! dswmpc-fpu: the square root's `unsafe` block (one FPU instruction), kept
//! out of the kernel, which forbids unsafe code, in a crate of one function.
//!
//! The QP's Givens rotations take a square root each (`qp::QpSolver`). On a
//! Cortex-M4F the FPU computes it in one instruction, VSQRT.F32, but stable
//! Rust offers no `f32::sqrt` in `core` (`core_float_math` is unstable), and
//! `libm::sqrtf` is a software routine there: replacing it cut the slowest
//! node step of Example 1's replay from 58,560 to 56,360 instructions. Both
//! are correctly rounded (IEEE 754 requires it of the square root), so the
//! result is the same bit for bit and the firmware still matches the host
//! kernel's f32 outputs exactly.
#![no_std]
#![deny(unsafe_code)]

/// The square root of `x`, correctly rounded.
///
/// On 32-bit Arm with the hard-float ABI (an FPU with single precision, such
/// as thumbv7em-none-eabihf), VSQRT.F32; elsewhere `libm::sqrtf`.
#[inline(always)]
pub fn sqrtf(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        let r: u32;
        // SAFETY: three FPU instructions on registers alone (no memory, no
        // stack, no flags but the FPU's cumulative exception bits); s15 is
        // declared clobbered. The operands go through core registers because
        // the `sreg` operand class needs the `vfp2` target feature, which
        // stable Rust does not let a crate name; every hard-float Arm target
        // has VSQRT.F32.
        #[allow(unsafe_code)]
        unsafe {
            core::arch::asm!(
                "vmov s15, {x}",
                "vsqrt.f32 s15, s15",
                "vmov {r}, s15",
                x = in(reg) x.to_bits(),
                r = lateout(reg) r,
                out("s15") _,
                options(pure, nomem, nostack),
            );
        }
        f32::from_bits(r)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}

#[cfg(test)]
mod tests {
    use super::sqrtf;

    /// Correctly rounded: equal to the f64 square root rounded to f32 (double
    /// rounding is innocuous for the square root from 53 to 24 bits, since
    /// 53 >= 2 * 24 + 2), over a sweep of the positive floats, zeros,
    /// infinity and NaN. On the host this checks the libm path; the
    /// firmware's self-test checks VSQRT.F32 against libm on the target.
    #[test]
    fn correctly_rounded() {
        for bits in (1u32..0x7f80_0000).step_by(4_093) {
            let v = f32::from_bits(bits);
            assert_eq!(
                sqrtf(v).to_bits(),
                (libm::sqrt(v as f64) as f32).to_bits(),
                "{v:e}"
            );
        }
        assert_eq!(sqrtf(0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!(sqrtf(-0.0).to_bits(), (-0.0f32).to_bits());
        assert_eq!(sqrtf(f32::INFINITY), f32::INFINITY);
        assert!(sqrtf(-1.0).is_nan());
        assert!(sqrtf(f32::NAN).is_nan());
    }
}
