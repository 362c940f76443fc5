//! The Model-Exchange side of an instance (FMI 2.0 section 3): the
//! continuous state the importer's integrator owns, and the derivatives,
//! outputs and partial derivatives the plant gives at it. No integrator
//! here: the importer sets time and states (fmi2SetTime,
//! fmi2SetContinuousStates) and asks for the rates (fmi2GetDerivatives).
//!
//! The model has no events: no event indicators, no time events, no
//! discrete states; a Coulomb friction that is switched on keeps its
//! smooth tanh law (docs/model.md section 6), so fmi2NewDiscreteStates always
//! reports that nothing needs an update.

use crate::plant::{check_state, Inputs, Plant, PlantError, State, STATES};

/// The continuous part of a Model-Exchange instance after initialization:
/// the plant, the time and the state as the importer last set them. The
/// inputs live in the instance's settings (as set, unclamped), like before
/// initialization.
#[derive(Clone, Debug, PartialEq)]
pub struct Continuous {
    /// The plant built from the instance's parameters and effects.
    pub plant: Plant,
    /// The time the importer set, s.
    pub time: f64,
    /// The continuous state x (docs/model.md section 4 order).
    pub state: State,
}

impl Continuous {
    /// Rebuilds the continuous part of a saved state, validating it (a
    /// saved state may come from bytes).
    pub fn restore(plant: Plant, time: f64, state: State) -> Result<Continuous, PlantError> {
        check_state(&state)?;
        if !time.is_finite() {
            return Err(PlantError::NonFinite {
                name: "time",
                value: time,
            });
        }
        Ok(Continuous { plant, time, state })
    }

    /// fmi2SetContinuousStates: all of `x` or nothing (a non-finite
    /// component is refused, naming it, and the state is unchanged).
    pub fn set_states(&mut self, x: &[f64]) -> Result<(), PlantError> {
        let mut next = State::zeros();
        next.copy_from_slice(x);
        check_state(&next)?;
        self.state = next;
        Ok(())
    }

    /// The state derivatives at the current time, state and `inputs`.
    pub fn derivatives(&self, inputs: &Inputs) -> State {
        self.plant.derivatives(&self.state, inputs)
    }
}

/// The event information fmi2NewDiscreteStates reports: nothing to update,
/// no termination, no changed states or nominals, no time event.
pub const NO_EVENTS: EventInfo = EventInfo {
    new_discrete_states_needed: false,
    terminate_simulation: false,
    nominals_changed: false,
    values_changed: false,
    next_event_time: None,
};

/// fmi2EventInfo as Rust data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventInfo {
    /// `newDiscreteStatesNeeded`.
    pub new_discrete_states_needed: bool,
    /// `terminateSimulation`.
    pub terminate_simulation: bool,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_changed: bool,
    /// `valuesOfContinuousStatesChanged`.
    pub values_changed: bool,
    /// `nextEventTime`, if defined.
    pub next_event_time: Option<f64>,
}

/// The number of continuous states an importer must pass (`nx`).
pub const CONTINUOUS_STATES: usize = STATES;
