//! dswmpc-kernel: the code that runs on every node's microcontroller.
//!
//! `no_std`, no allocator. This crate owns the layout of the static tables that
//! `dswmpc-codegen` emits ([`tables`]), the dense QP solver ([`qp`]), and builds
//! the controller step of Eq. 35 and the frame codec on them.
#![no_std]
#![forbid(unsafe_code)]

pub mod controller;
pub mod coordinator;
pub mod frames;
pub mod linalg;
pub mod node;
pub mod qp;
pub mod real;
pub mod tables;
