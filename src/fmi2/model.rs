//! What the exported functions ask of a model: the [`Model`] trait the
//! fmi2 layer is generic over (docs/design.md: "the layer is generic over the
//! model it exports", as Reference-FMUs' `fmi2Functions.c` is over its
//! `model.c`). One binary serves two models: the TRMS plant
//! ([`Instance`], Model Exchange and Co-Simulation) and its PID controller
//! ([`super::pid::PidInstance`], Co-Simulation), chosen by the GUID given
//! to fmi2Instantiate.
//!
//! The state machine check ([`Model::check_state`]) and the error path
//! ([`Model::fail`]) are written once here for both; the rest each model
//! implements. The Model-Exchange functions default to a refusal: a model
//! without that interface never gets there (its instances are
//! Co-Simulation ones, and every ME function's mask has only the ME bit).

use std::os::raw::c_void;

use crate::variables::{Type, Value};

use super::error::FmuError;
use super::fmu_state::FmuStateError;
use super::instance::{Instance, Interface, MachineState, Mask};
use super::logging::Logger;
use super::model_exchange::EventInfo;
use super::types::{Fmi2FmuState, Fmi2Status};

const NO_ME: FmuError = FmuError::Unsupported("this model has no Model-Exchange interface");

/// One model behind the C API: the methods the exported functions call
/// once the pointers are checked (no C types but the opaque FMU-state
/// handles here).
pub trait Model: Send {
    /// The importer's logger and the debug-logging settings.
    fn logger(&mut self) -> &mut Logger;
    /// The state machine's state.
    fn machine(&self) -> MachineState;
    /// The interface the instance was created for.
    fn interface(&self) -> Interface;
    /// Moves to the error state.
    fn enter_error(&mut self);

    /// Whether a function of mask `allowed` may be called now (the
    /// success path's test: a flag, no error value built).
    fn allows(&self, allowed: Mask) -> bool {
        allowed & self.interface().bit() != 0 && allowed & self.machine().bit() != 0
    }

    /// Refuses a call outside its allowed states, or of the other
    /// interface.
    fn check_state(&self, function: &'static str, allowed: Mask) -> Result<(), FmuError> {
        if allowed & self.interface().bit() == 0 {
            return Err(FmuError::WrongInterface {
                function,
                interface: self.interface().name(),
            });
        }
        if allowed & self.machine().bit() == 0 {
            return Err(FmuError::IllegalCall {
                function,
                state: self.machine().name(),
            });
        }
        Ok(())
    }

    /// Logs the reason of a failed call and enters the error state.
    fn fail(&mut self, function: &'static str, error: &FmuError) {
        let message = match error {
            FmuError::IllegalCall { .. } | FmuError::WrongInterface { .. } => error.to_string(),
            _ => format!("{function}: {error}"),
        };
        self.logger().error(&message);
        self.enter_error();
    }

    /// fmi2Reset.
    fn reset(&mut self) -> Result<Fmi2Status, FmuError>;
    /// fmi2SetupExperiment.
    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Fmi2Status, FmuError>;
    /// fmi2EnterInitializationMode.
    fn enter_initialization_mode(&mut self) -> Result<Fmi2Status, FmuError>;
    /// fmi2ExitInitializationMode.
    fn exit_initialization_mode(&mut self) -> Result<Fmi2Status, FmuError>;
    /// fmi2Terminate.
    fn terminate(&mut self) -> Result<Fmi2Status, FmuError>;
    /// fmi2Get*: hands each value to `write` with its position.
    fn get(
        &self,
        vrs: &[u32],
        ty: Type,
        write: &mut dyn FnMut(usize, Value),
    ) -> Result<(), FmuError>;
    /// fmi2Set*: in order, stopping at the first refusal.
    fn set(
        &mut self,
        vrs: &[u32],
        ty: Type,
        values: &mut dyn Iterator<Item = Value>,
    ) -> Result<Fmi2Status, FmuError>;

    /// fmi2GetReal: as [`Model::get`] of Reals into `out`. A model may
    /// answer its common reads without the per-value dispatch.
    fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        self.get(vrs, Type::Real, &mut |k, v| {
            if let Value::Real(x) = v {
                out[k] = x;
            }
        })
    }
    /// fmi2SetReal: as [`Model::set`] of Reals. A model may recognise an
    /// unchanged input without the per-value dispatch.
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<Fmi2Status, FmuError> {
        self.set(vrs, Type::Real, &mut values.iter().map(|&x| Value::Real(x)))
    }

    /// fmi2GetFMUstate: a new state in `*slot` if it is NULL, else the
    /// state there (one of this instance's) overwritten.
    fn get_fmu_state(&mut self, slot: &mut Fmi2FmuState) -> Result<(), FmuError>;
    /// fmi2SetFMUstate (`state` non-NULL, dereferenced only if it is one
    /// of this instance's).
    fn set_fmu_state(&mut self, state: Fmi2FmuState) -> Result<Fmi2Status, FmuError>;
    /// fmi2FreeFMUstate of a non-NULL state: false if it is not ours.
    fn free_fmu_state(&mut self, state: Fmi2FmuState) -> bool;
    /// The serialized bytes of one of this instance's states.
    fn serialize_fmu_state(&mut self, state: Fmi2FmuState) -> Result<Vec<u8>, FmuError>;
    /// A new state from serialized bytes, checked whole.
    fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<Fmi2FmuState, FmuError>;

    /// fmi2DoStep.
    fn do_step(&mut self, current: f64, h: f64) -> Result<Fmi2Status, FmuError>;
    /// fmi2SetRealInputDerivatives.
    fn set_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Result<Fmi2Status, FmuError>;
    /// fmi2GetRealStatus(fmi2LastSuccessfulTime).
    fn last_successful_time(&self) -> f64;
    /// fmi2GetDirectionalDerivative.
    fn directional_derivative(
        &self,
        _unknowns: &[u32],
        _knowns: &[u32],
        _seed: &[f64],
        _out: &mut [f64],
    ) -> Result<Fmi2Status, FmuError> {
        Err(FmuError::Unsupported(
            "providesDirectionalDerivative is false for this model",
        ))
    }

    /// fmi2EnterEventMode (ME).
    fn enter_event_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        Err(NO_ME)
    }
    /// fmi2NewDiscreteStates (ME).
    fn new_discrete_states(&mut self) -> Result<EventInfo, FmuError> {
        Err(NO_ME)
    }
    /// fmi2EnterContinuousTimeMode (ME).
    fn enter_continuous_time_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        Err(NO_ME)
    }
    /// fmi2CompletedIntegratorStep (ME).
    fn completed_integrator_step(&mut self) -> Result<(bool, bool), FmuError> {
        Err(NO_ME)
    }
    /// fmi2SetTime (ME).
    fn set_time(&mut self, _t: f64) -> Result<Fmi2Status, FmuError> {
        Err(NO_ME)
    }
    /// fmi2SetContinuousStates (ME).
    fn set_continuous_states(&mut self, _x: &[f64]) -> Result<Fmi2Status, FmuError> {
        Err(NO_ME)
    }
    /// fmi2GetContinuousStates (ME).
    fn get_continuous_states(&self, _out: &mut [f64]) -> Result<Fmi2Status, FmuError> {
        Err(NO_ME)
    }
    /// fmi2GetDerivatives (ME).
    fn get_derivatives(&self, _out: &mut [f64]) -> Result<Fmi2Status, FmuError> {
        Err(NO_ME)
    }
    /// fmi2GetNominalsOfContinuousStates (ME).
    fn get_nominals(&self, _out: &mut [f64]) -> Result<Fmi2Status, FmuError> {
        Err(NO_ME)
    }
    /// fmi2GetEventIndicators (ME).
    fn get_event_indicators(&self, _ni: usize) -> Result<Fmi2Status, FmuError> {
        Err(NO_ME)
    }
}

/// A model's saved FMU state: plain data with a byte form in the envelope
/// of [`super::bytes`] (magic, version, GUID, length, checksum).
pub trait SavedState: Sized {
    /// The serialized bytes, for the model of this GUID.
    fn serialize(&self, guid: &str) -> Vec<u8>;
    /// The state from serialized bytes, checked whole (envelope and GUID).
    fn deserialize(bytes: &[u8], guid: &str) -> Result<Self, FmuStateError>;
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

    /// fmi2GetFMUstate: `saved` into a new state if `*slot` is NULL, else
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

impl<S: SavedState> Kept<S> {
    /// fmi2SerializeFMUstate's bytes of the state at `p` (one of these).
    pub fn serialize(&mut self, p: Fmi2FmuState, guid: &str) -> Result<Vec<u8>, FmuError> {
        Ok(self.get(p)?.serialize(guid))
    }

    /// fmi2DeSerializeFMUstate: a new state from `bytes`, checked whole.
    pub fn deserialize(&mut self, bytes: &[u8], guid: &str) -> Result<Fmi2FmuState, FmuError> {
        let saved = S::deserialize(bytes, guid)?;
        Ok(self.keep(saved))
    }
}

/// The TRMS plant: forwards to [`Instance`]'s methods.
impl Model for Instance {
    fn logger(&mut self) -> &mut Logger {
        &mut self.logger
    }
    fn machine(&self) -> MachineState {
        Instance::machine(self)
    }
    fn interface(&self) -> Interface {
        Instance::interface(self)
    }
    fn enter_error(&mut self) {
        Instance::enter_error(self)
    }
    fn reset(&mut self) -> Result<Fmi2Status, FmuError> {
        Instance::reset(self)
    }
    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Fmi2Status, FmuError> {
        Instance::setup_experiment(self, tolerance, start_time, stop_time)
    }
    fn enter_initialization_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        Instance::enter_initialization_mode(self)
    }
    fn exit_initialization_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        Instance::exit_initialization_mode(self)
    }
    fn terminate(&mut self) -> Result<Fmi2Status, FmuError> {
        Instance::terminate(self)
    }
    fn get(
        &self,
        vrs: &[u32],
        ty: Type,
        write: &mut dyn FnMut(usize, Value),
    ) -> Result<(), FmuError> {
        Instance::get(self, vrs, ty, write)
    }
    fn set(
        &mut self,
        vrs: &[u32],
        ty: Type,
        values: &mut dyn Iterator<Item = Value>,
    ) -> Result<Fmi2Status, FmuError> {
        Instance::set(self, vrs, ty, values)
    }
    fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        Instance::get_reals(self, vrs, out)
    }
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<Fmi2Status, FmuError> {
        Instance::set_reals(self, vrs, values)
    }
    fn get_fmu_state(&mut self, slot: &mut Fmi2FmuState) -> Result<(), FmuError> {
        let saved = self.save();
        self.saved.save_into(slot, saved)
    }
    fn set_fmu_state(&mut self, state: Fmi2FmuState) -> Result<Fmi2Status, FmuError> {
        let saved = *self.saved.get(state)?;
        self.restore(&saved)
    }
    fn free_fmu_state(&mut self, state: Fmi2FmuState) -> bool {
        self.saved.release(state)
    }
    fn serialize_fmu_state(&mut self, state: Fmi2FmuState) -> Result<Vec<u8>, FmuError> {
        self.saved.serialize(state, &self.guid)
    }
    fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<Fmi2FmuState, FmuError> {
        self.saved.deserialize(bytes, &self.guid)
    }
    fn do_step(&mut self, current: f64, h: f64) -> Result<Fmi2Status, FmuError> {
        Instance::do_step(self, current, h)
    }
    fn set_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Result<Fmi2Status, FmuError> {
        Instance::set_input_derivatives(self, vrs, orders, values)
    }
    fn last_successful_time(&self) -> f64 {
        Instance::last_successful_time(self)
    }
    fn directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<Fmi2Status, FmuError> {
        Instance::directional_derivative(self, unknowns, knowns, seed, out)
    }
    fn enter_event_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        Instance::enter_event_mode(self)
    }
    fn new_discrete_states(&mut self) -> Result<EventInfo, FmuError> {
        Instance::new_discrete_states(self)
    }
    fn enter_continuous_time_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        Instance::enter_continuous_time_mode(self)
    }
    fn completed_integrator_step(&mut self) -> Result<(bool, bool), FmuError> {
        Instance::completed_integrator_step(self)
    }
    fn set_time(&mut self, t: f64) -> Result<Fmi2Status, FmuError> {
        Instance::set_time(self, t)
    }
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<Fmi2Status, FmuError> {
        Instance::set_continuous_states(self, x)
    }
    fn get_continuous_states(&self, out: &mut [f64]) -> Result<Fmi2Status, FmuError> {
        Instance::get_continuous_states(self, out)
    }
    fn get_derivatives(&self, out: &mut [f64]) -> Result<Fmi2Status, FmuError> {
        Instance::get_derivatives(self, out)
    }
    fn get_nominals(&self, out: &mut [f64]) -> Result<Fmi2Status, FmuError> {
        Instance::get_nominals(self, out)
    }
    fn get_event_indicators(&self, ni: usize) -> Result<Fmi2Status, FmuError> {
        Instance::get_event_indicators(self, ni)
    }
}
