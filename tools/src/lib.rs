//! The tools around the TRMS plant model: the diagnosis workflow that
//! compares the model with measured records and names the missing effect
//! ([`diagnose`]), the experiments that drive a simulation with generated
//! or tabulated inputs ([`experiment`]), PNG figures ([`plot`]), the
//! trim, linearization and its export ([`linearize`]), and the full
//! model's gap to the reduced one as the pads stiffen ([`gap`]). It uses the FMU
//! crate (`trms`) as a library: the same plant and simulation as the FMU,
//! never its C API.

pub mod diagnose;
pub mod experiment;
pub mod gap;
pub mod linearize;
pub mod plot;
