//! This crate holds cross-crate integration tests of the DSwMPC workspace (see
//! `tests/`); it has no library code of its own.
