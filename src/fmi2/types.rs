//! The C types of FMI 2.0, declared once, from the standard's headers
//! `fmi2TypesPlatform.h` (platform types, section 2.1.2) and
//! `fmi2FunctionTypes.h` (status, callbacks, section 2.1.3 and 2.1.5).
//!
//! The crate `fmi-sys` was considered for these declarations: it runs
//! bindgen at build time, which needs libclang, absent on a fresh machine.
//! The few types below are stable since 2014 and are written by hand.

use std::os::raw::{c_char, c_int, c_uint, c_void};

/// `fmi2Real`: a C `double`.
pub type Fmi2Real = f64;
/// `fmi2Integer`: a C `int`.
pub type Fmi2Integer = c_int;
/// `fmi2Boolean`: a C `int`, [`FMI2_TRUE`] or [`FMI2_FALSE`].
pub type Fmi2Boolean = c_int;
/// `fmi2Char`: a C `char`.
pub type Fmi2Char = c_char;
/// `fmi2String`: `const fmi2Char*`, NUL-terminated.
pub type Fmi2String = *const Fmi2Char;
/// `fmi2Byte`: a C `char` (the serialized FMU state's element type).
pub type Fmi2Byte = c_char;
/// `fmi2ValueReference`: a C `unsigned int`.
pub type Fmi2ValueReference = c_uint;
/// `fmi2Component`: the instance handle, opaque to the importer.
pub type Fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's handle, passed back to the
/// logger and stepFinished callbacks.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: a saved FMU state, opaque to the importer.
pub type Fmi2FmuState = *mut c_void;

/// `fmi2True`.
pub const FMI2_TRUE: Fmi2Boolean = 1;
/// `fmi2False`.
pub const FMI2_FALSE: Fmi2Boolean = 0;

/// `fmi2Status` (section 2.1.3). Ordered by severity, so `max` gives the
/// worse of two.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Fmi2Status {
    /// All well.
    Ok = 0,
    /// Things are not quite right; the computation can continue.
    Warning = 1,
    /// Only part of a computation was done (not used by this FMU).
    Discard = 2,
    /// The instance cannot continue (except by Reset, SetFMUstate, FreeInstance).
    Error = 3,
    /// The model computations are irreparably corrupted (never returned).
    Fatal = 4,
    /// An asynchronous step is running (never returned).
    Pending = 5,
}

impl Fmi2Status {
    /// The status's name as in the header, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Fmi2Status::Ok => "fmi2OK",
            Fmi2Status::Warning => "fmi2Warning",
            Fmi2Status::Discard => "fmi2Discard",
            Fmi2Status::Error => "fmi2Error",
            Fmi2Status::Fatal => "fmi2Fatal",
            Fmi2Status::Pending => "fmi2Pending",
        }
    }
}

/// `fmi2Type` (section 2.1.5): the interface an instance is created for.
/// Taken as a raw `c_int` at the boundary, since an importer may pass any
/// integer; these are the two legal values.
pub mod fmi2_type {
    use std::os::raw::c_int;
    /// `fmi2ModelExchange`.
    pub const MODEL_EXCHANGE: c_int = 0;
    /// `fmi2CoSimulation`.
    pub const CO_SIMULATION: c_int = 1;
}

/// `fmi2StatusKind` (section 4.2.3), taken as a raw `c_int` for the same
/// reason as [`fmi2_type`].
pub mod fmi2_status_kind {
    use std::os::raw::c_int;
    /// `fmi2DoStepStatus`.
    pub const DO_STEP_STATUS: c_int = 0;
    /// `fmi2PendingStatus`.
    pub const PENDING_STATUS: c_int = 1;
    /// `fmi2LastSuccessfulTime`.
    pub const LAST_SUCCESSFUL_TIME: c_int = 2;
    /// `fmi2Terminated`.
    pub const TERMINATED: c_int = 3;
}

/// `fmi2CallbackLogger`: variadic in C. The FMU only calls it, always with
/// a preformatted message and no variadic arguments (Rust cannot define a
/// C-variadic function on stable, and does not need to).
pub type Fmi2CallbackLogger = unsafe extern "C" fn(
    Fmi2ComponentEnvironment,
    Fmi2String,
    Fmi2Status,
    Fmi2String,
    Fmi2String,
    ...
);

/// `fmi2CallbackAllocateMemory(nobj, size)`.
pub type Fmi2CallbackAllocateMemory = unsafe extern "C" fn(usize, usize) -> *mut c_void;
/// `fmi2CallbackFreeMemory(obj)`.
pub type Fmi2CallbackFreeMemory = unsafe extern "C" fn(*mut c_void);
/// `fmi2StepFinished(componentEnvironment, status)`.
pub type Fmi2StepFinished = unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status);

/// `fmi2CallbackFunctions` (section 2.1.5). Every pointer may be NULL
/// (`None`); the struct is only valid during fmi2Instantiate, so the FMU
/// copies what it keeps.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Fmi2CallbackFunctions {
    /// The logger; NULL: the FMU logs nothing.
    pub logger: Option<Fmi2CallbackLogger>,
    /// Memory allocation (unused: canNotUseMemoryManagementFunctions="true").
    pub allocate_memory: Option<Fmi2CallbackAllocateMemory>,
    /// Memory release (unused, as above).
    pub free_memory: Option<Fmi2CallbackFreeMemory>,
    /// For asynchronous steps (unused: fmi2DoStep is synchronous).
    pub step_finished: Option<Fmi2StepFinished>,
    /// The importer's handle, passed back to the logger.
    pub component_environment: Fmi2ComponentEnvironment,
}

/// `fmi2EventInfo` (section 3.2.2), the argument of the Model-Exchange
/// function fmi2NewDiscreteStates (which this Co-Simulation FMU refuses).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct Fmi2EventInfo {
    /// `newDiscreteStatesNeeded`.
    pub new_discrete_states_needed: Fmi2Boolean,
    /// `terminateSimulation`.
    pub terminate_simulation: Fmi2Boolean,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_of_continuous_states_changed: Fmi2Boolean,
    /// `valuesOfContinuousStatesChanged`.
    pub values_of_continuous_states_changed: Fmi2Boolean,
    /// `nextEventTimeDefined`.
    pub next_event_time_defined: Fmi2Boolean,
    /// `nextEventTime`.
    pub next_event_time: Fmi2Real,
}

/// `fmi2TypesPlatform`, the answer of fmi2GetTypesPlatform.
pub const TYPES_PLATFORM: &std::ffi::CStr = c"default";
/// `fmi2Version`, the answer of fmi2GetVersion.
pub const VERSION: &std::ffi::CStr = c"2.0";

const _: () = {
    // The layout the headers imply on the platforms we ship (linux64).
    assert!(std::mem::size_of::<Fmi2Status>() == std::mem::size_of::<c_int>());
    assert!(std::mem::size_of::<Fmi2CallbackFunctions>() == 5 * std::mem::size_of::<usize>());
};
