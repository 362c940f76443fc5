//! The C types of FMI 3.0, declared once, from the standard's headers
//! `fmi3PlatformTypes.h` and `fmi3FunctionTypes.h` (section 2.2). Written
//! by hand for the reason of [`crate::fmi2::types`] (no bindgen, so no
//! libclang, on a fresh machine); the few declarations are fixed by the
//! standard.
//!
//! `fmi3Boolean` is C's `bool`. Where the FMU reads booleans from the
//! importer's memory (fmi3SetBoolean's array) it reads bytes
//! ([`Fmi3BooleanByte`]) and takes any non-zero byte as true, so a C
//! caller's stray value cannot become an invalid Rust `bool`.

use std::os::raw::{c_char, c_void};

use crate::fmi2::types::Fmi2Status;

/// `fmi3Instance`: the instance handle, opaque to the importer.
pub type Fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`: the importer's handle, passed back to its
/// callbacks.
pub type Fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`: a saved FMU state, opaque to the importer.
pub type Fmi3FmuState = *mut c_void;
/// `fmi3ValueReference`: `uint32_t`.
pub type Fmi3ValueReference = u32;
/// `fmi3Float32`.
pub type Fmi3Float32 = f32;
/// `fmi3Float64`.
pub type Fmi3Float64 = f64;
/// `fmi3Boolean`: C `bool`, written by the FMU as 0 or 1.
pub type Fmi3Boolean = bool;
/// An `fmi3Boolean` read from the importer's memory, as its byte.
pub type Fmi3BooleanByte = u8;
/// `fmi3Char`.
pub type Fmi3Char = c_char;
/// `fmi3String`: `const fmi3Char*`, NUL-terminated.
pub type Fmi3String = *const Fmi3Char;
/// `fmi3Byte`: `uint8_t`.
pub type Fmi3Byte = u8;
/// `fmi3Binary`: `const fmi3Byte*`.
pub type Fmi3Binary = *const Fmi3Byte;
/// `fmi3Clock`: C `bool` (read as its byte, as [`Fmi3BooleanByte`]).
pub type Fmi3Clock = u8;

/// `fmi3Status` (section 2.2.3), ordered by severity.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Fmi3Status {
    /// All well.
    Ok = 0,
    /// Things are not quite right; the computation can continue.
    Warning = 1,
    /// The step was not done in full (never returned: no early return).
    Discard = 2,
    /// The instance cannot continue (except by Reset, SetFMUState,
    /// FreeInstance).
    Error = 3,
    /// The model computations are irreparably corrupted (never returned).
    Fatal = 4,
}

impl From<Fmi2Status> for Fmi3Status {
    /// The same meaning under the same code (fmi2Pending, which FMI 3.0
    /// has not, is never produced by this FMU; it maps to Error).
    fn from(status: Fmi2Status) -> Fmi3Status {
        match status {
            Fmi2Status::Ok => Fmi3Status::Ok,
            Fmi2Status::Warning => Fmi3Status::Warning,
            Fmi2Status::Discard => Fmi3Status::Discard,
            Fmi2Status::Error | Fmi2Status::Pending => Fmi3Status::Error,
            Fmi2Status::Fatal => Fmi3Status::Fatal,
        }
    }
}

/// `fmi3IntervalQualifier` (clocks; this FMU has none).
pub type Fmi3IntervalQualifier = i32;
/// `fmi3DependencyKind` (variable dependencies).
pub type Fmi3DependencyKind = i32;

/// `fmi3LogMessageCallback`.
pub type Fmi3LogMessageCallback = unsafe extern "C" fn(
    environment: Fmi3InstanceEnvironment,
    status: Fmi3Status,
    category: Fmi3String,
    message: Fmi3String,
);

/// `fmi3IntermediateUpdateCallback` (never called: no intermediate
/// update).
pub type Fmi3IntermediateUpdateCallback = unsafe extern "C" fn(
    environment: Fmi3InstanceEnvironment,
    intermediate_update_time: Fmi3Float64,
    intermediate_variable_set_requested: Fmi3Boolean,
    intermediate_variable_get_allowed: Fmi3Boolean,
    intermediate_step_finished: Fmi3Boolean,
    can_return_early: Fmi3Boolean,
    early_return_requested: *mut Fmi3Boolean,
    early_return_time: *mut Fmi3Float64,
);

/// `fmi3ClockUpdateCallback` (Scheduled Execution, refused).
pub type Fmi3ClockUpdateCallback = unsafe extern "C" fn(environment: Fmi3InstanceEnvironment);
/// `fmi3LockPreemptionCallback` (Scheduled Execution, refused).
pub type Fmi3LockPreemptionCallback = unsafe extern "C" fn();
/// `fmi3UnlockPreemptionCallback` (Scheduled Execution, refused).
pub type Fmi3UnlockPreemptionCallback = unsafe extern "C" fn();

/// fmi3GetVersion's answer.
pub const VERSION: &std::ffi::CStr = c"3.0";
