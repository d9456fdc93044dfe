//! The BLAS and LAPACK routines that Clarabel's SDP cone calls, in Rust.
//!
//! Clarabel's PSD cone (the LMI for the terminal weights P, design step 1)
//! calls eleven routines through the `blas` and `lapack` crates: `?gemm`,
//! `?gemv`, `?symv`, `?syrk`, `?syr2k`, `?potrf`, `?potrs`, `?gesv`,
//! `?syevr`, `?gesdd` and `?gesvd`. An optimized BLAS picks its kernels by
//! the CPU it runs on (OpenBLAS's `OPENBLAS_CORETYPE`), so the same spec gave
//! other P, and other tables, on other machines. These are plain loops in a
//! fixed order, and the two hard factorizations (the symmetric eigen
//! decomposition and the SVD) are nalgebra's, which has no run-time dispatch:
//! the same binary gives the same bits on every x86_64, and Rust never fuses
//! a multiply and an add on its own, so other targets agree as well.
//!
//! Link it by naming it once in the crate that runs the SDP:
//!
//! ```ignore
//! extern crate dswmpc_lapack; // provides dgemm_, dsyevr_, ... for Clarabel's `sdp` feature
//! ```
//!
//! [`dense`] is the safe core over column-major slices (tested beside it);
//! [`abi`] is the Fortran ABI over it, the only unsafe code.

pub mod abi;
pub mod dense;
