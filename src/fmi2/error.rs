//! The fmi2 layer's errors. Each becomes fmi2Error plus a message logged
//! through the importer's logger (category logStatusError), prefixed with
//! the function's name.

use thiserror::Error;

use crate::config::ConfigError;
use crate::plant::PlantError;
use crate::simulation::SimulationError;

use super::fmu_state::FmuStateError;
use super::logging::UnknownCategory;

/// Why an FMI call failed.
#[derive(Error, Debug)]
pub enum FmuError {
    /// A call not allowed in the current state (FMI 2.0 section 4.2.4).
    #[error("Illegal call sequence: {function} is not allowed in state {state}")]
    IllegalCall {
        /// The function called.
        function: &'static str,
        /// The instance's state.
        state: &'static str,
    },
    /// A function of the other interface (a Model-Exchange function in a
    /// Co-Simulation instance or the reverse).
    #[error("Illegal call sequence: {function} is not a function of {interface} instances")]
    WrongInterface {
        /// The function called.
        function: &'static str,
        /// The instance's interface.
        interface: &'static str,
    },
    /// A NULL pointer where the standard requires a valid one.
    #[error("argument '{0}' is NULL")]
    NullArgument(&'static str),
    /// An array length that cannot describe memory.
    #[error("argument '{0}' is too large to be an array length")]
    BadLength(&'static str),
    /// A value reference of no variable of the requested type.
    #[error("value reference {vr} names no {ty} variable of this FMU")]
    UnknownValueReference {
        /// The value reference.
        vr: u32,
        /// The type asked for.
        ty: &'static str,
    },
    /// A variable that cannot be set in this state.
    #[error("variable '{name}' cannot be set in state {state}: {reason}")]
    NotSettable {
        /// The variable.
        name: String,
        /// The instance's state.
        state: &'static str,
        /// Which variables can be set there (section 4.2.4).
        reason: &'static str,
    },
    /// A non-finite Real refused.
    #[error("'{name}' = {value} is refused: not a finite number (the last valid value is kept)")]
    NonFinite {
        /// The variable.
        name: String,
        /// The refused value.
        value: f64,
    },
    /// A refused argument value.
    #[error("{0}")]
    InvalidArgument(String),
    /// A function or capability this FMU does not provide.
    #[error("not supported: {0}")]
    Unsupported(&'static str),
    /// The plant refused a parameter, an effect or a combination.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The simulation failed (the state is unchanged).
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// The full model (`model = full`) refused a value or failed.
    #[error(transparent)]
    FullModel(#[from] super::full_model::FullModelError),
    /// The configuration in the resources is malformed.
    #[error("resources/config.toml: {0}")]
    Config(#[from] ConfigError),
    /// A refused FMU state or serialized state.
    #[error(transparent)]
    FmuState(#[from] FmuStateError),
    /// fmi2SetDebugLogging with an undeclared category.
    #[error(transparent)]
    Category(#[from] UnknownCategory),
    /// A panic caught at the C boundary (a bug: please report it).
    #[error("internal error (caught panic): {0}")]
    Panic(String),
}
