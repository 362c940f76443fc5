//! The FMI 3.0 Model-Exchange and Co-Simulation interfaces of the TRMS
//! model: a second face of the generic instance
//! ([`crate::fmi2::instance::Instance`]), in the same binary as the FMI
//! 2.0 one (the function names differ, so one `TRMS.so` serves both
//! archives). The plant, the simulation, the variable table (value
//! references shared with FMI 2.0), the settability rule and the FMU
//! states are the ones FMI 2.0 uses.
//!
//! - [`types`]: the C types of the standard's headers.
//! - [`mask`]: the allowed-state masks of the fmi3 functions.
//! - [`exports`]: the exported C functions, guarding every call.

pub mod exports;
pub mod mask;
pub mod types;
