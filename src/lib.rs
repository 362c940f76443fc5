//! The twin-rotor MIMO system (TRMS, Feedback Instruments 33-220) as a
//! bond-graph plant model, a stiff integrator, and the FMI 2.0
//! Co-Simulation and Model Exchange FMU around them: what goes into the
//! FMU's binary, and nothing else (the `trms` command line, the diagnosis
//! and the packaging are the workspace's other crates).
//!
//! Layers, top to bottom (see `docs/design.md`): the FMI 2.0 C API
//! ([`fmi2`]), the variables table that drives it and writes the model
//! description ([`variables`]), the simulation ([`simulation`]: state,
//! inputs and the stiff integrators of [`solver`]), and the plant
//! ([`plant`]: the reduced model of `docs/model.md`, its sub-models and
//! parameters). Beside them: the bond-graph core and the full 61-state
//! TRMS assembled from it ([`bond_graph`]), configurations of parameters
//! and effects ([`config`]), and the PID law of the closed-loop FMU
//! ([`controller`]).

pub mod bond_graph;
pub mod config;
pub mod controller;
pub mod fmi2;
pub mod fmi3;
pub mod plant;
pub mod simulation;
pub mod solver;
pub mod variables;
