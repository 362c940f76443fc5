//! The twin-rotor MIMO system (TRMS, Feedback Instruments 33-220) as a
//! bond-graph plant model, a stiff integrator, and an FMI 2.0
//! Co-Simulation FMU around them.
//!
//! Layers, top to bottom (see `DESIGN.md`): the FMI 2.0 C API
//! ([`fmi2`]), the variables table ([`variables`]), the simulation
//! ([`simulation`]: state, inputs and the stiff integrator of [`solver`]),
//! and the plant ([`plant`]: bond-graph sub-models of the seed paper).

pub mod bond_graph;
pub mod config;
pub mod controller;
pub mod fmi2;
pub mod plant;
pub mod simulation;
pub mod solver;
pub mod variables;
