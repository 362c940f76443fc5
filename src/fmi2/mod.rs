//! The FMI 2.0 Model-Exchange and Co-Simulation interfaces of the TRMS model.
//!
//! - [`types`]: the C types of the standard's headers.
//! - [`logging`]: messages through the importer's logger callback (its
//!   categories are the model description's,
//!   [`crate::variables::log_category`]).
//! - [`machine`]: the state machines of sections 4.2.4 (CS) and 3.2.3
//!   (ME), and FMI 3.0's, on one state type; the fmi2 functions' masks; the
//!   one rule of which variable may be set in which state.
//! - [`instance`]: the generic instance of any model, for either standard:
//!   state machine, settability, logger, FMU states and their envelope.
//! - [`model`]: the [`model::Model`] trait, what differs per model (the
//!   TRMS plant and the PID controller are two models of one binary), and
//!   the FMU-state store ([`model::Kept`]).
//! - [`trms`]: the TRMS plant as a model: settings, the running
//!   simulation, the variables' Get/Set, the directional derivatives.
//! - [`model_exchange`]: the continuous state of an ME instance.
//! - [`full_model`]: the full 61-state model of a CS instance with
//!   `model = full`.
//! - [`fmu_state`]: saved and serialized FMU states (section 2.1.8).
//! - [`pid`]: the PID controller as a model (`TRMS_PID.fmu`).
//! - [`bytes`]: the byte form of serialized FMU states.
//! - [`exports`]: the exported C functions, guarding every call.
//! - [`error`]: the layer's errors, each an fmi2Error with a logged reason.

pub mod bytes;
pub mod error;
pub mod exports;
pub mod fmu_state;
pub mod full_model;
pub mod instance;
pub mod logging;
pub mod machine;
pub mod model;
pub mod model_exchange;
pub mod pid;
pub mod trms;
pub mod types;
