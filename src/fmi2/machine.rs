//! The state machines of an instance, for both standards the binary
//! exports: the states of FMI 2.0 Co-Simulation (section 4.2.4) and Model
//! Exchange (section 3.2.3) and of FMI 3.0 (section 2.3.1, "the state
//! machine": Configuration, Step and Reconfiguration Mode added) on one
//! [`MachineState`] type, the interfaces ([`Interface`]), the standard an
//! instance was created through ([`Standard`]), the allowed-state masks of
//! the fmi2 functions ([`mask`]; the fmi3 ones are in
//! [`crate::fmi3::mask`]), and the one rule of which variable may be set
//! in which state ([`check_settable`]), written from the causality,
//! variability and initial of the variable's row.
//!
//! The masks: every function has one [`Mask`], the states it is allowed in
//! plus the interfaces it belongs to ([`mask::CS`], [`mask::ME`]); a call
//! passes when both the instance's state and its interface are in the mask.
//! The states that only one interface reaches (stepComplete, eventMode,
//! ...) need no interface bit of their own, but the shared ones
//! (instantiated, terminated, error, ...) do: fmi2GetRealStatus in an ME
//! instance's terminated state is refused by the interface bit.

use crate::variables::{Causality, Initial, Variability};

/// The states an instance can be in, of both standards. The first eight
/// are FMI 2.0's (stepInProgress and stepCanceled never occur: fmi2DoStep
/// is synchronous; nor does fatal: no error corrupts the process); FMI 3.0
/// shares instantiated, initializationMode, eventMode, continuousTimeMode,
/// terminated and error, and adds the last three. A state's code (its
/// position in [`MachineState::ALL`]) is what serialized FMU states store.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MachineState {
    /// After Instantiate or Reset.
    Instantiated,
    /// Between EnterInitializationMode and ExitInitializationMode.
    InitializationMode,
    /// FMI 2.0 CS: ready for fmi2DoStep.
    StepComplete,
    /// FMI 2.0 CS: after an fmi2DoStep that returned fmi2Discard (never: a
    /// failed step returns fmi2Error); kept for the masks of section 4.2.4.
    StepFailed,
    /// After Terminate.
    Terminated,
    /// After any Error status.
    Error,
    /// ME: after ExitInitializationMode or EnterEventMode.
    EventMode,
    /// ME: after EnterContinuousTimeMode (the importer integrates).
    ContinuousTimeMode,
    /// FMI 3.0: between fmi3EnterConfigurationMode (from Instantiated) and
    /// fmi3ExitConfigurationMode: structural parameters may be set.
    ConfigurationMode,
    /// FMI 3.0: Configuration Mode entered from Step or Event Mode (only
    /// for tunable structural parameters, which this FMU has none of; kept
    /// for the masks).
    ReconfigurationMode,
    /// FMI 3.0 CS: ready for fmi3DoStep.
    StepMode,
}

impl MachineState {
    /// Every state, in code order (also the serialized code).
    pub const ALL: [MachineState; 11] = [
        MachineState::Instantiated,
        MachineState::InitializationMode,
        MachineState::StepComplete,
        MachineState::StepFailed,
        MachineState::Terminated,
        MachineState::Error,
        MachineState::EventMode,
        MachineState::ContinuousTimeMode,
        MachineState::ConfigurationMode,
        MachineState::ReconfigurationMode,
        MachineState::StepMode,
    ];

    /// The state's bit in a [`Mask`].
    pub fn bit(self) -> Mask {
        1 << (self as u32)
    }

    /// The state's name in the FMI 2.0 standard (the FMI 3.0 ones have
    /// [`MachineState::name_in`]).
    pub fn name(self) -> &'static str {
        match self {
            MachineState::Instantiated => "instantiated",
            MachineState::InitializationMode => "initializationMode",
            MachineState::StepComplete => "stepComplete",
            MachineState::StepFailed => "stepFailed",
            MachineState::Terminated => "terminated",
            MachineState::Error => "error",
            MachineState::EventMode => "eventMode",
            MachineState::ContinuousTimeMode => "continuousTimeMode",
            MachineState::ConfigurationMode => "configurationMode",
            MachineState::ReconfigurationMode => "reconfigurationMode",
            MachineState::StepMode => "stepMode",
        }
    }

    /// The state's name as `standard` writes it (FMI 3.0: "Step Mode").
    pub fn name_in(self, standard: Standard) -> &'static str {
        match standard {
            Standard::Fmi2 => self.name(),
            Standard::Fmi3 => match self {
                MachineState::Instantiated => "Instantiated",
                MachineState::InitializationMode => "Initialization Mode",
                MachineState::StepComplete => "stepComplete (FMI 2.0)",
                MachineState::StepFailed => "stepFailed (FMI 2.0)",
                MachineState::Terminated => "Terminated",
                MachineState::Error => "Error",
                MachineState::EventMode => "Event Mode",
                MachineState::ContinuousTimeMode => "Continuous-Time Mode",
                MachineState::ConfigurationMode => "Configuration Mode",
                MachineState::ReconfigurationMode => "Reconfiguration Mode",
                MachineState::StepMode => "Step Mode",
            },
        }
    }

    /// Whether `standard`'s state machine has this state.
    pub fn belongs_to(self, standard: Standard) -> bool {
        match self {
            MachineState::StepComplete | MachineState::StepFailed => standard == Standard::Fmi2,
            MachineState::ConfigurationMode
            | MachineState::ReconfigurationMode
            | MachineState::StepMode => standard == Standard::Fmi3,
            _ => true,
        }
    }

    /// The interface whose state machine has this state, if only one has.
    pub fn interface(self) -> Option<Interface> {
        match self {
            MachineState::StepComplete | MachineState::StepFailed | MachineState::StepMode => {
                Some(Interface::CoSimulation)
            }
            MachineState::EventMode | MachineState::ContinuousTimeMode => {
                Some(Interface::ModelExchange)
            }
            _ => None,
        }
    }

    /// Whether the running model exists in this state (after
    /// initialization; in error it may or may not).
    pub fn is_running(self) -> bool {
        !matches!(
            self,
            MachineState::Instantiated
                | MachineState::InitializationMode
                | MachineState::ConfigurationMode
                | MachineState::Error
        )
    }

    /// Whether a Co-Simulation instance may step now (stepComplete of FMI
    /// 2.0, Step Mode of FMI 3.0).
    pub fn is_stepping(self) -> bool {
        matches!(self, MachineState::StepComplete | MachineState::StepMode)
    }
}

/// The standard an instance was created through (fmi2Instantiate or
/// fmi3Instantiate*): it names the states and functions in messages, picks
/// the state after initialization, and tags serialized FMU states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Standard {
    /// FMI 2.0.
    Fmi2,
    /// FMI 3.0.
    Fmi3,
}

impl Standard {
    /// The prefix of the standard's function names.
    pub fn prefix(self) -> &'static str {
        match self {
            Standard::Fmi2 => "fmi2",
            Standard::Fmi3 => "fmi3",
        }
    }

    /// The standard's name.
    pub fn name(self) -> &'static str {
        match self {
            Standard::Fmi2 => "FMI 2.0",
            Standard::Fmi3 => "FMI 3.0",
        }
    }
}

/// The interface an instance was created for (fmi2Instantiate's fmuType,
/// or which fmi3Instantiate* was called).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    /// Model Exchange.
    ModelExchange,
    /// Co-Simulation.
    CoSimulation,
}

impl Interface {
    /// The interface's bit in a [`Mask`].
    pub fn bit(self) -> Mask {
        match self {
            Interface::ModelExchange => mask::ME,
            Interface::CoSimulation => mask::CS,
        }
    }

    /// The interface's name in the standard.
    pub fn name(self) -> &'static str {
        match self {
            Interface::ModelExchange => "Model Exchange",
            Interface::CoSimulation => "Co-Simulation",
        }
    }
}

/// A set of states in which a function may be called, and the
/// interfaces it belongs to (bits 16 and 17).
pub type Mask = u32;

/// Builds a mask of `states` (no interface bit).
pub const fn states(states: &[MachineState]) -> Mask {
    let mut m = 0;
    let mut k = 0;
    while k < states.len() {
        m |= 1 << states[k] as u32;
        k += 1;
    }
    m
}

/// The allowed-state masks of FMI 2.0 sections 4.2.4 (Co-Simulation) and
/// 3.2.3 (Model Exchange): one table for both interfaces.
pub mod mask {
    use super::{states as s, MachineState::*, Mask};
    /// Functions of Co-Simulation instances.
    pub const CS: Mask = 1 << 16;
    /// Functions of Model-Exchange instances.
    pub const ME: Mask = 1 << 17;
    /// Both interfaces.
    pub const BOTH: Mask = CS | ME;
    /// Every state of either interface and standard (SetDebugLogging,
    /// Reset, FreeInstance, FMU-state functions).
    pub const ANY: Mask = ((1 << super::MachineState::ALL.len()) - 1) | BOTH;
    /// fmi2SetupExperiment, fmi2EnterInitializationMode.
    pub const INSTANTIATED: Mask = s(&[Instantiated]) | BOTH;
    /// fmi2ExitInitializationMode.
    pub const INITIALIZATION: Mask = s(&[InitializationMode]) | BOTH;
    /// fmi2DoStep.
    pub const STEP_COMPLETE: Mask = s(&[StepComplete]) | CS;
    /// fmi2Terminate: stepComplete or stepFailed (CS), eventMode or
    /// continuousTimeMode (ME).
    pub const TERMINATE: Mask =
        s(&[StepComplete, StepFailed, EventMode, ContinuousTimeMode]) | BOTH;
    /// fmi2Get*: initializationMode (initial values), stepComplete,
    /// eventMode, continuousTimeMode and terminated, and stepFailed/error
    /// for debugging.
    pub const GET: Mask = s(&[
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
        EventMode,
        ContinuousTimeMode,
    ]) | BOTH;
    /// fmi2Set* (which variable, per state: [`super::check_settable`]).
    pub const SET: Mask = s(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        EventMode,
        ContinuousTimeMode,
    ]) | BOTH;
    /// fmi2GetDirectionalDerivative (both interfaces, as fmi2Get*).
    pub const DIRECTIONAL: Mask = GET;
    /// fmi2SetRealInputDerivatives.
    pub const SET_INPUT_DERIVATIVES: Mask =
        s(&[Instantiated, InitializationMode, StepComplete]) | CS;
    /// fmi2GetRealOutputDerivatives.
    pub const GET_OUTPUT_DERIVATIVES: Mask = s(&[
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]) | CS;
    /// fmi2CancelStep (refused with a reason in every state: the step is
    /// never in progress).
    pub const CANCEL: Mask = s(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]) | CS;
    /// fmi2Get*Status.
    pub const STATUS: Mask = s(&[StepComplete, StepFailed, Terminated]) | CS;
    /// fmi2EnterEventMode, fmi2SetTime.
    pub const EVENT_OR_CONTINUOUS: Mask = s(&[EventMode, ContinuousTimeMode]) | ME;
    /// fmi2NewDiscreteStates, fmi2EnterContinuousTimeMode.
    pub const EVENT: Mask = s(&[EventMode]) | ME;
    /// fmi2CompletedIntegratorStep, fmi2SetContinuousStates.
    pub const CONTINUOUS: Mask = s(&[ContinuousTimeMode]) | ME;
    /// fmi2GetEventIndicators, fmi2GetContinuousStates.
    pub const GET_STATES: Mask = s(&[
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        Terminated,
        Error,
    ]) | ME;
    /// fmi2GetDerivatives.
    pub const GET_DERIVATIVES: Mask = s(&[EventMode, ContinuousTimeMode, Terminated, Error]) | ME;
    /// fmi2GetNominalsOfContinuousStates.
    pub const NOMINALS: Mask = s(&[
        Instantiated,
        EventMode,
        ContinuousTimeMode,
        Terminated,
        Error,
    ]) | ME;
}

/// What a row declares that decides where it may be set: its causality,
/// variability and initial, and whether FMI 3.0 calls it a structural
/// parameter (FMI 2.0 has no such causality: there the row is a fixed
/// parameter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Declared {
    /// `causality` (FMI 2.0 section 2.2.7).
    pub causality: Causality,
    /// `variability`.
    pub variability: Variability,
    /// `initial`, if written.
    pub initial: Option<Initial>,
    /// `causality="structuralParameter"` in the FMI 3.0 description.
    pub structural: bool,
}

/// Which variables each state lets Set* change (FMI 2.0 sections 4.2.4
/// and 3.2.3; FMI 3.0 section 2.3.1), the reason logged when a row is not
/// among them.
pub mod settable {
    /// Instantiated and initializationMode.
    pub const BEFORE_INIT: &str = "only inputs and variables with initial exact or approx can be set before and during initialization";
    /// stepComplete, eventMode, Step Mode.
    pub const RUNNING: &str =
        "only inputs and tunable parameters can be set in stepComplete and eventMode";
    /// continuousTimeMode.
    pub const CONTINUOUS: &str = "only continuous inputs can be set in continuousTimeMode";
    /// Configuration Mode.
    pub const CONFIGURATION: &str = "only structural parameters can be set in Configuration Mode";
    /// FMI 3.0: structural parameters outside Configuration Mode.
    pub const STRUCTURAL: &str =
        "a structural parameter can be set in Instantiated and Configuration Mode only";
    /// States where nothing may be set.
    pub const NOTHING: &str = "no variable can be set in this state";
}

/// The rule of the standards' "Summary of calls" tables for
/// fmi2Set*/fmi3Set*: may a row declared as `v` be set in `state`? The
/// reason when not (one of [`settable`]).
///
/// - instantiated: variability != constant and initial exact or approx
///   (FMI 2.0 footnote "for a variable with variability != constant that
///   has initial = exact or approx"), and inputs (their start value is
///   required and used as given, FMI 2.0 section 2.2.7);
/// - initializationMode: variability != constant and initial exact, or
///   causality input (FMI 3.0: not a structural parameter);
/// - stepComplete, eventMode, Step Mode: causality input, or causality
///   parameter and variability tunable;
/// - continuousTimeMode: causality input and variability continuous;
/// - Configuration Mode (FMI 3.0): structural parameters; Reconfiguration
///   Mode: tunable structural parameters;
/// - every other state: nothing.
///
/// FMI 2.0 has no structural parameters, so `structural` counts only in an
/// FMI 3.0 instance (`standard`).
pub fn check_settable(
    state: MachineState,
    standard: Standard,
    v: Declared,
) -> Result<(), &'static str> {
    let input = v.causality == Causality::Input;
    let structural = v.structural && standard == Standard::Fmi3;
    let tunable_parameter =
        v.causality == Causality::Parameter && v.variability == Variability::Tunable;
    let (ok, reason) = match state {
        MachineState::Instantiated => (
            input || matches!(v.initial, Some(Initial::Exact | Initial::Approx)),
            settable::BEFORE_INIT,
        ),
        MachineState::InitializationMode if structural => (false, settable::STRUCTURAL),
        MachineState::InitializationMode => (
            input || v.initial == Some(Initial::Exact),
            settable::BEFORE_INIT,
        ),
        MachineState::StepComplete | MachineState::EventMode | MachineState::StepMode
            if structural =>
        {
            (false, settable::STRUCTURAL)
        }
        MachineState::StepComplete | MachineState::EventMode | MachineState::StepMode => {
            (input || tunable_parameter, settable::RUNNING)
        }
        MachineState::ContinuousTimeMode => (
            input && v.variability == Variability::Continuous,
            settable::CONTINUOUS,
        ),
        MachineState::ConfigurationMode => (structural, settable::CONFIGURATION),
        MachineState::ReconfigurationMode => (
            structural && v.variability == Variability::Tunable,
            settable::CONFIGURATION,
        ),
        MachineState::StepFailed | MachineState::Terminated | MachineState::Error => {
            (false, settable::NOTHING)
        }
    };
    if ok {
        Ok(())
    } else {
        Err(reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Causality::*;
    use MachineState::*;

    /// One row of the standards' tables: a declaration and the states of
    /// each standard where Set* accepts it, written from the text of FMI
    /// 2.0 sections 4.2.4 and 3.2.3 (footnotes of the "Summary of calls"
    /// tables) and FMI 3.0 section 2.3.1, not from the rule above.
    struct Case {
        causality: Causality,
        variability: Variability,
        initial: Option<Initial>,
        structural: bool,
        fmi2: &'static [MachineState],
        fmi3: &'static [MachineState],
    }

    const CASES: &[Case] = &[
        // An input: every state but terminated/error; continuousTimeMode
        // only if continuous.
        Case {
            causality: Input,
            variability: Variability::Continuous,
            initial: None,
            structural: false,
            fmi2: &[
                Instantiated,
                InitializationMode,
                StepComplete,
                EventMode,
                ContinuousTimeMode,
            ],
            fmi3: &[
                Instantiated,
                InitializationMode,
                EventMode,
                ContinuousTimeMode,
                StepMode,
            ],
        },
        Case {
            causality: Input,
            variability: Variability::Discrete,
            initial: None,
            structural: false,
            fmi2: &[Instantiated, InitializationMode, StepComplete, EventMode],
            fmi3: &[Instantiated, InitializationMode, EventMode, StepMode],
        },
        // A fixed parameter, initial exact: before initialization only.
        Case {
            causality: Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            structural: false,
            fmi2: &[Instantiated, InitializationMode],
            fmi3: &[Instantiated, InitializationMode],
        },
        // A tunable parameter: also while stepping and in event mode.
        Case {
            causality: Parameter,
            variability: Variability::Tunable,
            initial: Some(Initial::Exact),
            structural: false,
            fmi2: &[Instantiated, InitializationMode, StepComplete, EventMode],
            fmi3: &[Instantiated, InitializationMode, EventMode, StepMode],
        },
        // A calculated parameter with initial approx: instantiated only
        // (an iteration start value).
        Case {
            causality: CalculatedParameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Approx),
            structural: false,
            fmi2: &[Instantiated],
            fmi3: &[Instantiated],
        },
        // Outputs and locals computed by the model: never.
        Case {
            causality: Output,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            structural: false,
            fmi2: &[],
            fmi3: &[],
        },
        Case {
            causality: Local,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            structural: false,
            fmi2: &[],
            fmi3: &[],
        },
        // A fixed structural parameter (FMI 3.0), initial exact: in FMI
        // 3.0 Instantiated and Configuration Mode; in FMI 2.0 (a fixed
        // parameter there) before initialization.
        Case {
            causality: Parameter,
            variability: Variability::Fixed,
            initial: Some(Initial::Exact),
            structural: true,
            fmi2: &[Instantiated, InitializationMode],
            fmi3: &[Instantiated, ConfigurationMode],
        },
        // A tunable structural parameter: also Reconfiguration Mode.
        Case {
            causality: Parameter,
            variability: Variability::Tunable,
            initial: Some(Initial::Exact),
            structural: true,
            fmi2: &[Instantiated, InitializationMode, StepComplete, EventMode],
            fmi3: &[Instantiated, ConfigurationMode, ReconfigurationMode],
        },
    ];

    #[test]
    fn the_settability_rule_is_the_standards_table() {
        for case in CASES {
            let v = Declared {
                causality: case.causality,
                variability: case.variability,
                initial: case.initial,
                structural: case.structural,
            };
            for (standard, allowed) in [(Standard::Fmi2, case.fmi2), (Standard::Fmi3, case.fmi3)] {
                for state in MachineState::ALL
                    .into_iter()
                    .filter(|s| s.belongs_to(standard))
                {
                    assert_eq!(
                        check_settable(state, standard, v).is_ok(),
                        allowed.contains(&state),
                        "{v:?} in {} of {}",
                        state.name(),
                        standard.name()
                    );
                }
            }
        }
    }

    #[test]
    fn masks_keep_states_and_interfaces_apart() {
        // Every state bit lies below the interface bits.
        assert!(MachineState::ALL.iter().all(|s| s.bit() < mask::CS));
        assert_eq!(mask::CS & mask::ME, 0);
        // The FMI 2.0 masks name no FMI 3.0 state but in ANY.
        let fmi3_only = states(&[ConfigurationMode, ReconfigurationMode, StepMode]);
        for m in [mask::GET, mask::SET, mask::TERMINATE, mask::STEP_COMPLETE] {
            assert_eq!(m & fmi3_only, 0);
        }
    }
}
