//! What differs per model: the [`Model`] trait the generic
//! [`super::instance::Instance`] is built on (docs/design.md: "the layer is
//! generic over the model it exports", as Reference-FMUs' `fmi2Functions.c`
//! and `fmi3Functions.c` are over their `model.c`). One binary serves two
//! models: the TRMS plant ([`super::trms::Trms`], Model Exchange and
//! Co-Simulation, FMI 2.0 and 3.0) and its PID controller
//! ([`super::pid::Pid`], FMI 2.0 Co-Simulation), chosen by the GUID or
//! instantiation token given to Instantiate.
//!
//! A model implements only what is its own: the variable table, get and
//! set of a value, the experiment, its start at the end of initialization,
//! its step, its saved-state type, and (TRMS) the continuous state of
//! Model Exchange and the directional derivatives. The state machine, the
//! settability rule, the logger, the kept FMU states and the serialized
//! envelope are the instance's, written once. The Model-Exchange methods
//! default to a refusal: a model without that interface never gets there
//! (its instances are Co-Simulation ones, and every ME function's mask has
//! only the ME bit).

use std::os::raw::c_void;

use crate::variables::{Type, Value, Variable};

use super::error::FmuError;
use super::fmu_state::FmuStateError;
use super::logging::Logger;
use super::machine::{MachineState, Standard};
use super::types::{Fmi2FmuState, Fmi2Status};

const NO_ME: FmuError = FmuError::Unsupported("this model has no Model-Exchange interface");

/// Where a value is set: what [`Model::set_value`] may need for its
/// messages (the logger for warnings and events, the state and function
/// names for refusals).
pub struct SetContext<'a> {
    /// The instance's logger.
    pub logger: &'a Logger,
    /// The instance's state, as its standard names it.
    pub state: &'static str,
    /// The Set function called (fmi2SetReal, fmi3SetFloat64, ...).
    pub function: &'static str,
}

/// One model behind the C APIs: what the generic instance asks of it once
/// the pointers, the state and (for Set) the settability of each row are
/// checked.
pub trait Model: Send + Sized {
    /// What a row of the table reads or writes in the model.
    type Access: Copy;
    /// A saved FMU state: plain data.
    type Saved: SavedState;

    /// The variable table, in value-reference order.
    fn variables(&self) -> &[Variable<Self::Access>];
    /// The model's GUID (FMI 2.0) and instantiation token (FMI 3.0).
    fn guid(&self) -> &str;
    /// Whether the FMI 3.0 description declares the row a structural
    /// parameter (none unless the model says so).
    fn is_structural(&self, _v: &Variable<Self::Access>) -> bool {
        false
    }

    /// Back to the defaults of instantiation (Reset).
    fn reset(&mut self);
    /// The experiment: tolerance (if defined), start and stop time.
    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<(), FmuError>;
    /// ExitInitializationMode: builds the running model from the values
    /// set so far (`function` names the call in its messages).
    fn start(&mut self, logger: &Logger, function: &str) -> Result<(), FmuError>;
    /// The model's time (the start time before initialization).
    fn time(&self) -> f64;

    /// Get*: hands each value to `write` with its position; writes
    /// nothing for a reference of no row of type `ty`.
    fn get(
        &self,
        vrs: &[u32],
        ty: Type,
        write: &mut dyn FnMut(usize, Value),
    ) -> Result<(), FmuError>;
    /// The common Real reads without the per-value dispatch: false if a
    /// value needs [`Model::get`] (`out` may then hold some values).
    fn get_reals_direct(&self, _vrs: &[u32], _out: &mut [f64]) -> bool {
        false
    }
    /// Whether every value of a SetReal while stepping is a held input
    /// equal to it already (so the set changes nothing).
    fn inputs_held(&self, _vrs: &[u32], _values: &[f64]) -> bool {
        false
    }
    /// Sets the row `vr` (its type and settability checked) to `value`;
    /// fmi2Warning when the value was adjusted (a clamped command).
    fn set_value(
        &mut self,
        vr: u32,
        value: Value,
        at: &SetContext<'_>,
    ) -> Result<Fmi2Status, FmuError>;

    /// A plain-data copy of the model in state `machine` (GetFMUState).
    fn save(&self, machine: MachineState) -> Self::Saved;
    /// Restores a saved copy, validated; returns its state (SetFMUState).
    fn restore(&mut self, saved: &Self::Saved) -> Result<MachineState, FmuError>;

    /// DoStep(current, h), from the model's time.
    fn do_step(&mut self, current: f64, h: f64) -> Result<(), FmuError>;
    /// fmi2SetRealInputDerivatives.
    fn set_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Result<(), FmuError>;
    /// GetDirectionalDerivative: `out` = J `seed`, J the partial derivatives
    /// of the `unknowns` with respect to the `knowns` at the current point.
    fn directional_derivative(
        &self,
        _unknowns: &[u32],
        _knowns: &[u32],
        _seed: &[f64],
        _out: &mut [f64],
    ) -> Result<(), FmuError> {
        Err(FmuError::Unsupported(
            "providesDirectionalDerivative is false for this model",
        ))
    }

    /// ME: SetTime.
    fn set_time(&mut self, _t: f64) -> Result<(), FmuError> {
        Err(NO_ME)
    }
    /// ME: SetContinuousStates.
    fn set_continuous_states(&mut self, _x: &[f64]) -> Result<(), FmuError> {
        Err(NO_ME)
    }
    /// ME: GetContinuousStates (in initializationMode: the initial state).
    fn get_continuous_states(&self, _out: &mut [f64]) -> Result<(), FmuError> {
        Err(NO_ME)
    }
    /// ME: GetDerivatives / fmi3GetContinuousStateDerivatives.
    fn get_derivatives(&self, _out: &mut [f64]) -> Result<(), FmuError> {
        Err(NO_ME)
    }
    /// ME: GetNominalsOfContinuousStates.
    fn get_nominals(&self, _out: &mut [f64]) -> Result<(), FmuError> {
        Err(NO_ME)
    }
    /// ME: the number of continuous states.
    fn continuous_states(&self) -> usize {
        0
    }
}

/// A model's saved FMU state: plain data with a byte form in the envelope
/// of [`super::bytes`] (magic, version, GUID, length, checksum), whose
/// magic tells the standard it was saved through.
pub trait SavedState: Sized + Copy {
    /// The serialized bytes, for the model of this GUID, in `standard`'s
    /// envelope.
    fn serialize(&self, guid: &str, standard: Standard) -> Vec<u8>;
    /// The state from serialized bytes, checked whole (envelope, standard,
    /// GUID and every value).
    fn deserialize(bytes: &[u8], guid: &str, standard: Standard) -> Result<Self, FmuStateError>;
}

/// The saved states an instance handed out, owned by it (so it can
/// recognise them by address and frees them with itself). Boxed: the
/// importer holds the addresses, which must not move when the vector grows.
#[derive(Debug)]
pub struct Kept<S>(Vec<Box<S>>);

impl<S> Default for Kept<S> {
    fn default() -> Self {
        Kept(Vec::new())
    }
}

impl<S> Kept<S> {
    /// Keeps `saved` and returns its address (the importer's handle).
    pub fn keep(&mut self, saved: S) -> Fmi2FmuState {
        let mut b = Box::new(saved);
        let p: *mut S = &mut *b;
        self.0.push(b);
        p.cast::<c_void>()
    }

    /// The state at address `p`, if this instance handed it out (`p` is
    /// only compared, never dereferenced); else the Foreign error.
    pub fn get(&mut self, p: Fmi2FmuState) -> Result<&mut S, FmuStateError> {
        self.0
            .iter_mut()
            .map(|b| &mut **b)
            .find(|s| std::ptr::eq(*s, p.cast::<S>()))
            .ok_or(FmuStateError::Foreign(p as usize))
    }

    /// GetFMUState: `saved` into a new state if `*slot` is NULL, else
    /// over the state there, which must be one of these.
    pub fn save_into(&mut self, slot: &mut Fmi2FmuState, saved: S) -> Result<(), FmuError> {
        if slot.is_null() {
            *slot = self.keep(saved);
        } else {
            *self.get(*slot)? = saved;
        }
        Ok(())
    }

    /// Frees the state at `p`; false if it is not one of these.
    pub fn release(&mut self, p: Fmi2FmuState) -> bool {
        match self
            .0
            .iter()
            .position(|b| std::ptr::eq(&**b, p.cast::<S>()))
        {
            Some(k) => {
                self.0.swap_remove(k);
                true
            }
            None => false,
        }
    }
}
