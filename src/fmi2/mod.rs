//! The FMI 2.0 Co-Simulation interface of the TRMS model.
//!
//! - [`types`]: the C types of the standard's headers.
//! - [`logging`]: messages through the importer's logger callback.

pub mod logging;
pub mod types;
