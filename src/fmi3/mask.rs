//! The allowed-state masks of the fmi3 functions (FMI 3.0 section 2.3.1,
//! the state machine, and sections 3.2 and 4.2, Model Exchange's and
//! Co-Simulation's): one table on the shared [`MachineState`] type, with
//! the interface bits of [`crate::fmi2::machine::mask`]. This FMU declares
//! no Event Mode for Co-Simulation (`hasEventMode` false: instantiation
//! with eventModeUsed is refused), no clocks, no early return and no
//! Scheduled Execution, so a Co-Simulation instance lives in Instantiated,
//! Configuration Mode, Initialization Mode, Step Mode, Terminated and
//! Error, and a Model-Exchange one in Instantiated, Configuration Mode,
//! Initialization Mode, Event Mode, Continuous-Time Mode, Terminated and
//! Error.

use crate::fmi2::machine::mask::{BOTH, CS, ME};
use crate::fmi2::machine::{states as s, MachineState::*, Mask};

/// Every state of FMI 3.0 (SetDebugLogging, Reset, FreeInstance).
pub const ANY: Mask = s(&[
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    ReconfigurationMode,
    Terminated,
    Error,
]) | BOTH;
/// fmi3EnterInitializationMode.
pub const INSTANTIATED: Mask = s(&[Instantiated]) | BOTH;
/// fmi3EnterConfigurationMode: from Instantiated, and from Step or Event
/// Mode for tunable structural parameters (this FMU has none: refused
/// there with that reason).
pub const ENTER_CONFIGURATION: Mask = s(&[Instantiated, StepMode, EventMode]) | BOTH;
/// fmi3ExitConfigurationMode.
pub const CONFIGURATION: Mask = s(&[ConfigurationMode, ReconfigurationMode]) | BOTH;
/// fmi3ExitInitializationMode.
pub const INITIALIZATION: Mask = s(&[InitializationMode]) | BOTH;
/// fmi3Terminate.
pub const TERMINATE: Mask = s(&[EventMode, ContinuousTimeMode, StepMode]) | BOTH;
/// fmi3Get{VariableType}: the initial values in Initialization Mode,
/// structural parameters in (Re)Configuration Mode, everything once
/// running and terminated, and in Error for debugging.
pub const GET: Mask = s(&[
    ConfigurationMode,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    ReconfigurationMode,
    Terminated,
    Error,
]) | BOTH;
/// fmi3Set{VariableType} (which variable, per state:
/// [`crate::fmi2::machine::check_settable`]).
pub const SET: Mask = s(&[
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    ReconfigurationMode,
]) | BOTH;
/// The FMU-state functions: every state but the (Re)Configuration Modes,
/// where the structure the state would describe is being changed.
pub const FMU_STATE: Mask = s(&[
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    Terminated,
    Error,
]) | BOTH;
/// fmi3GetDirectionalDerivative, fmi3GetAdjointDerivative.
pub const DERIVATIVES: Mask = s(&[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    Terminated,
    Error,
]) | BOTH;
/// fmi3GetNumberOfVariableDependencies, fmi3GetVariableDependencies.
pub const DEPENDENCIES: Mask = s(&[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    Terminated,
]) | BOTH;
/// The clock functions (Get/Set Clock, Interval, Shift): refused with a
/// reason in every state (no clocks).
pub const CLOCKS: Mask = ANY;
/// fmi3EnterEventMode: from Continuous-Time Mode (ME), and from Step Mode
/// (CS with event mode, which is refused there with its reason).
pub const ENTER_EVENT: Mask = s(&[ContinuousTimeMode, StepMode]) | BOTH;
/// fmi3EvaluateDiscreteStates, fmi3UpdateDiscreteStates.
pub const EVENT: Mask = s(&[EventMode]) | BOTH;
/// fmi3EnterContinuousTimeMode.
pub const ENTER_CONTINUOUS: Mask = s(&[EventMode]) | ME;
/// fmi3CompletedIntegratorStep, fmi3SetContinuousStates.
pub const CONTINUOUS: Mask = s(&[ContinuousTimeMode]) | ME;
/// fmi3SetTime.
pub const SET_TIME: Mask = s(&[EventMode, ContinuousTimeMode]) | ME;
/// fmi3GetContinuousStates, fmi3GetEventIndicators.
pub const GET_STATES: Mask = s(&[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]) | ME;
/// fmi3GetContinuousStateDerivatives.
pub const GET_DERIVATIVES: Mask = s(&[EventMode, ContinuousTimeMode, Terminated, Error]) | ME;
/// fmi3GetNominalsOfContinuousStates.
pub const NOMINALS: Mask = s(&[
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]) | ME;
/// fmi3GetNumberOfContinuousStates, fmi3GetNumberOfEventIndicators: any
/// state but the (Re)Configuration Modes (where the numbers may change).
pub const NUMBERS: Mask = FMU_STATE & !CS;
/// fmi3EnterStepMode: Event Mode of a Co-Simulation (never reached here).
pub const ENTER_STEP: Mask = s(&[EventMode]) | CS;
/// fmi3DoStep.
pub const STEP: Mask = s(&[StepMode]) | CS;
/// fmi3GetOutputDerivatives.
pub const OUTPUT_DERIVATIVES: Mask = s(&[StepMode, Terminated, Error]) | CS;
/// fmi3ActivateModelPartition (Scheduled Execution, which no instance
/// is): refused with its reason in every state.
pub const PARTITION: Mask = ANY;
