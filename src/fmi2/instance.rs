//! One FMU instance of any model, for either standard: what is the same
//! for every model, written once. It owns the state machine (the state,
//! the masks' check, the error transition, reset, the state after
//! initialization), the importer's logger, the FMU states handed out and
//! their serialized envelope, and the one rule of which variable may be set
//! in which state ([`super::machine::check_settable`], applied from the
//! row's causality, variability and initial); the model ([`Model`]) does
//! the rest. The fmi2 functions ([`super::exports`]) and the fmi3 ones
//! ([`crate::fmi3`]) are two faces of this type.
//!
//! Choices:
//! - Every call that returns Error moves the instance to the `error`
//!   state (FMI 2.0 section 2.1.3, FMI 3.0 section 2.2.4: the simulation
//!   cannot continue with it); from there Reset, SetFMUState (to a state
//!   saved earlier), FreeInstance, Get* (for debugging) and
//!   SetDebugLogging work.
//! - Reset keeps the debug-logging settings, and saved FMU states stay
//!   valid.

use crate::variables::{Type, Value, Variable};

use super::error::FmuError;
use super::logging::{Category, Logger};
use super::machine::{check_settable, Declared, Interface, MachineState, Mask, Standard};
use super::model::{Kept, Model, SavedState, SetContext};
use super::model_exchange::{EventInfo, NO_EVENTS};
use super::types::{Fmi2FmuState, Fmi2Status};

/// One instance: the life cycle around a model `M`.
#[derive(Debug)]
pub struct Instance<M: Model> {
    /// The importer's logger and debug-logging settings.
    pub logger: Logger,
    interface: Interface,
    standard: Standard,
    machine: MachineState,
    kept: Kept<M::Saved>,
    /// The model.
    pub model: M,
}

impl<M: Model> Instance<M> {
    /// An instance of `model` in state instantiated.
    pub fn new(logger: Logger, interface: Interface, standard: Standard, model: M) -> Self {
        Instance {
            logger,
            interface,
            standard,
            machine: MachineState::Instantiated,
            kept: Kept::default(),
            model,
        }
    }

    /// The current state.
    pub fn machine(&self) -> MachineState {
        self.machine
    }

    /// The interface the instance was created for.
    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// The standard the instance was created through.
    pub fn standard(&self) -> Standard {
        self.standard
    }

    /// The current state's name, as the instance's standard writes it.
    pub fn state_name(&self) -> &'static str {
        self.machine.name_in(self.standard)
    }

    /// Whether a function of mask `allowed` may be called now (the
    /// success path's test: a flag, no error value built).
    pub fn allows(&self, allowed: Mask) -> bool {
        allowed & self.interface.bit() != 0 && allowed & self.machine.bit() != 0
    }

    /// Refuses a call outside its allowed states, or of the other
    /// interface.
    pub fn check_state(&self, function: &'static str, allowed: Mask) -> Result<(), FmuError> {
        if allowed & self.interface.bit() == 0 {
            return Err(FmuError::WrongInterface {
                function,
                interface: self.interface.name(),
            });
        }
        if allowed & self.machine.bit() == 0 {
            return Err(FmuError::IllegalCall {
                function,
                state: self.state_name(),
            });
        }
        Ok(())
    }

    /// Logs the reason of a failed call and enters the error state.
    pub fn fail(&mut self, function: &'static str, error: &FmuError) {
        let message = match error {
            FmuError::IllegalCall { .. } | FmuError::WrongInterface { .. } => error.to_string(),
            _ => format!("{function}: {error}"),
        };
        self.logger.error(&message);
        self.machine = MachineState::Error;
    }

    /// Moves to `state` (a transition the caller's mask has allowed).
    pub fn enter(&mut self, state: MachineState) {
        self.machine = state;
    }

    /// EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        self.machine = MachineState::InitializationMode;
        Ok(Fmi2Status::Ok)
    }

    /// ME: EnterEventMode.
    pub fn enter_event_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        self.machine = MachineState::EventMode;
        Ok(Fmi2Status::Ok)
    }

    /// ME: EnterContinuousTimeMode.
    pub fn enter_continuous_time_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        self.machine = MachineState::ContinuousTimeMode;
        Ok(Fmi2Status::Ok)
    }

    /// ME: CompletedIntegratorStep's (enterEventMode, terminateSimulation),
    /// never requested (no model has state or step events).
    pub fn completed_integrator_step(&self) -> (bool, bool) {
        (false, false)
    }

    /// Reset: back to instantiated with the model's defaults.
    pub fn reset(&mut self) -> Result<Fmi2Status, FmuError> {
        self.model.reset();
        self.machine = MachineState::Instantiated;
        self.logger.info(
            Category::Events,
            &format!(
                "{}Reset: back to instantiated with the defaults",
                self.standard.prefix()
            ),
        );
        Ok(Fmi2Status::Ok)
    }

    /// fmi2SetupExperiment, or the experiment of fmi3EnterInitializationMode.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Fmi2Status, FmuError> {
        self.model
            .setup_experiment(tolerance, start_time, stop_time)?;
        Ok(Fmi2Status::Ok)
    }

    /// ExitInitializationMode: starts the model; Model Exchange goes to
    /// eventMode, Co-Simulation to stepComplete (FMI 2.0) or Step Mode
    /// (FMI 3.0, event mode not used).
    pub fn exit_initialization_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        let function = match self.standard {
            Standard::Fmi2 => "fmi2ExitInitializationMode",
            Standard::Fmi3 => "fmi3ExitInitializationMode",
        };
        self.model.start(&self.logger, function)?;
        self.machine = match (self.interface, self.standard) {
            (Interface::ModelExchange, _) => MachineState::EventMode,
            (Interface::CoSimulation, Standard::Fmi2) => MachineState::StepComplete,
            (Interface::CoSimulation, Standard::Fmi3) => MachineState::StepMode,
        };
        Ok(Fmi2Status::Ok)
    }

    /// Terminate.
    pub fn terminate(&mut self) -> Result<Fmi2Status, FmuError> {
        self.machine = MachineState::Terminated;
        self.logger.info(
            Category::Events,
            &format!("{}Terminate", self.standard.prefix()),
        );
        Ok(Fmi2Status::Ok)
    }

    /// The row of `vr`, if it has type `ty`.
    pub fn variable(&self, vr: u32, ty: Type) -> Result<&Variable<M::Access>, FmuError> {
        self.model
            .variables()
            .get(vr as usize)
            .filter(|v| v.ty == ty)
            .ok_or_else(|| FmuError::UnknownValueReference { vr, ty: ty.name() })
    }

    /// Get* of type `ty`: each value to `write` with its position.
    pub fn get(
        &self,
        vrs: &[u32],
        ty: Type,
        write: &mut dyn FnMut(usize, Value),
    ) -> Result<(), FmuError> {
        self.model.get(vrs, ty, write)
    }

    /// GetReal/GetFloat64: the model's direct path where it has one (the
    /// states and inputs a master reads every step), else [`Model::get`],
    /// which gives the same values. Allocates nothing.
    pub fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        if self.model.get_reals_direct(vrs, out) {
            return Ok(());
        }
        self.get_reals_checked(vrs, out)
    }

    /// [`Model::get`] of Reals, out of line (so the direct path stays a
    /// small function).
    #[inline(never)]
    fn get_reals_checked(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        self.model.get(vrs, Type::Real, &mut |k, v| {
            if let Value::Real(x) = v {
                out[k] = x;
            }
        })
    }

    /// Set* of type `ty`, in order, stopping at the first refusal (the
    /// values before it are set): every row checked by the settability
    /// rule of the state, then set by the model. The worst status of the
    /// values (fmi2Warning for a clamped command). Allocates nothing unless
    /// a value is refused.
    pub fn set(
        &mut self,
        function: &'static str,
        vrs: &[u32],
        ty: Type,
        values: impl Iterator<Item = Value>,
    ) -> Result<Fmi2Status, FmuError> {
        let mut status = Fmi2Status::Ok;
        for (&vr, value) in vrs.iter().zip(values) {
            let v = self.variable(vr, ty)?;
            let declared = Declared {
                causality: v.causality,
                variability: v.variability,
                initial: v.initial,
                structural: self.model.is_structural(v),
            };
            if let Err(reason) = check_settable(self.machine, self.standard, declared) {
                return Err(FmuError::NotSettable {
                    name: v.name.clone(),
                    state: self.state_name(),
                    reason,
                });
            }
            let at = SetContext {
                logger: &self.logger,
                state: self.machine.name_in(self.standard),
                function,
            };
            status = status.max(self.model.set_value(vr, value, &at)?);
        }
        Ok(status)
    }

    /// SetReal/SetFloat64: while stepping, values that are the held inputs
    /// already (a master sets every input at every step, changed or not)
    /// are recognised by the model with one comparison each and change
    /// nothing; any other value, and every refusal, goes through
    /// [`Instance::set`] with its checks, statuses and messages.
    pub fn set_reals(
        &mut self,
        function: &'static str,
        vrs: &[u32],
        values: &[f64],
    ) -> Result<Fmi2Status, FmuError> {
        if self.machine.is_stepping() && self.model.inputs_held(vrs, values) {
            return Ok(Fmi2Status::Ok);
        }
        self.set_reals_checked(function, vrs, values)
    }

    /// [`Instance::set`] of Reals, out of line (so the unchanged-input
    /// path stays a small function).
    #[inline(never)]
    fn set_reals_checked(
        &mut self,
        function: &'static str,
        vrs: &[u32],
        values: &[f64],
    ) -> Result<Fmi2Status, FmuError> {
        self.set(
            function,
            vrs,
            Type::Real,
            values.iter().map(|&x| Value::Real(x)),
        )
    }

    /// GetFMUState: a new state in `*slot` if it is NULL, else the state
    /// there (one of this instance's) overwritten.
    pub fn get_fmu_state(&mut self, slot: &mut Fmi2FmuState) -> Result<(), FmuError> {
        let saved = self.model.save(self.machine);
        self.kept.save_into(slot, saved)
    }

    /// SetFMUState (`state` non-NULL, dereferenced only if it is one of
    /// this instance's).
    pub fn set_fmu_state(&mut self, state: Fmi2FmuState) -> Result<Fmi2Status, FmuError> {
        let saved = *self.kept.get(state)?;
        // Every kept state was saved by this instance or deserialized in
        // its standard's envelope (whose states are checked to be that
        // standard's), so its state machine's state is one of ours.
        self.machine = self.model.restore(&saved)?;
        self.logger.info(
            Category::Events,
            &format!(
                "{}SetFMUstate: state {} at t = {}",
                self.standard.prefix(),
                self.state_name(),
                self.model.time()
            ),
        );
        Ok(Fmi2Status::Ok)
    }

    /// FreeFMUState of a non-NULL state: false if it is not ours.
    pub fn free_fmu_state(&mut self, state: Fmi2FmuState) -> bool {
        self.kept.release(state)
    }

    /// The serialized bytes of one of this instance's states.
    pub fn serialize_fmu_state(&mut self, state: Fmi2FmuState) -> Result<Vec<u8>, FmuError> {
        let saved = self.kept.get(state)?;
        Ok(saved.serialize(self.model.guid(), self.standard))
    }

    /// A new state from serialized bytes, checked whole.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<Fmi2FmuState, FmuError> {
        let saved = M::Saved::deserialize(bytes, self.model.guid(), self.standard)?;
        Ok(self.kept.keep(saved))
    }

    /// DoStep.
    pub fn do_step(&mut self, current: f64, h: f64) -> Result<Fmi2Status, FmuError> {
        self.model.do_step(current, h)?;
        Ok(Fmi2Status::Ok)
    }

    /// The time reached (GetRealStatus(fmi2LastSuccessfulTime),
    /// fmi3DoStep's lastSuccessfulTime).
    pub fn last_successful_time(&self) -> f64 {
        self.model.time()
    }

    /// ME: NewDiscreteStates / fmi3UpdateDiscreteStates. No model of this
    /// binary has discrete states or events, so nothing ever needs an
    /// update ([`NO_EVENTS`]).
    pub fn new_discrete_states(&mut self) -> EventInfo {
        NO_EVENTS
    }

    /// ME: GetEventIndicators. No model has event indicators
    /// (numberOfEventIndicators = 0), so only ni = 0 is accepted.
    pub fn check_event_indicators(&self, ni: usize) -> Result<Fmi2Status, FmuError> {
        if ni != 0 {
            return Err(FmuError::InvalidArgument(format!(
                "ni = {ni} is refused: this FMU has no event indicators (numberOfEventIndicators = 0)"
            )));
        }
        Ok(Fmi2Status::Ok)
    }
}
