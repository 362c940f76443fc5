//! `trms diagnose`: where the model and a measured record disagree, which
//! missing effect of the library (docs/model.md section 6) explains it, fitted
//! and added, until no candidate is significant.

pub mod accept;
pub mod clues;
pub mod engine;
pub mod fit;
pub mod prior;
pub mod record;
pub mod report;
pub mod rig;
pub mod stats;
#[doc(hidden)]
pub mod synthetic;

use thiserror::Error;

use crate::experiment::ExperimentError;
use trms::config::ConfigError;
use trms::plant::PlantError;
use trms::simulation::SimulationError;

pub use engine::{diagnose, diagnose_with_holdouts, Diagnosis, HoldOut, Options};
pub use record::{simulate, Record, Trajectory};

/// Errors of the diagnosis.
#[derive(Error, Debug)]
pub enum DiagnoseError {
    /// The record file could not be read, or breaks the format.
    #[error(transparent)]
    File(#[from] ExperimentError),
    /// The record's rows break a rule (too few, not increasing, not finite).
    #[error("measured record: {0}")]
    Record(String),
    /// The configuration could not be read or written.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The model refused a parameter or effect.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The simulation could not be set up.
    #[error(transparent)]
    Setup(#[from] SimulationError),
    /// The simulation of the current model failed.
    #[error("simulating the model at t = {time} s: {source}")]
    Simulation {
        /// Time of the last good row.
        time: f64,
        /// The cause.
        source: SimulationError,
    },
    /// A simulation took more integrator steps than its bound (see
    /// [`record::simulate_within`]).
    #[error("simulating the model: more than {steps} integrator steps by t = {time} s")]
    TooCostly {
        /// The time reached, s.
        time: f64,
        /// The bound.
        steps: u64,
    },
    /// A report file could not be written.
    #[error("{path}: {message}")]
    Output {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}
