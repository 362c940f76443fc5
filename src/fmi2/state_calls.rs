//! The bodies of the FMU-state functions (FMI 2.0 section 2.1.8, FMI 3.0
//! section 2.3.6), shared by the fmi2 and fmi3 exports: pointer checks,
//! then the generic instance's get/set/free/serialize/deserialize. The
//! two standards differ only in the names their messages use
//! ([`Names`]).

use std::os::raw::c_void;

use super::error::FmuError;
use super::exports::{out, slice, slice_mut};
use super::fmu_state::FmuStateError;
use super::instance::Instance;
use super::model::Model;
use super::types::Fmi2Status;

/// The names a standard gives the FMU-state argument and the size
/// function, for the messages.
pub struct Names {
    /// `FMUstate` (FMI 2.0) or `FMUState` (FMI 3.0).
    pub state: &'static str,
    /// The SerializedFMUStateSize function's name.
    pub size_function: &'static str,
}

/// FMI 2.0's names.
pub const FMI2: Names = Names {
    state: "FMUstate",
    size_function: "fmi2SerializedFMUstateSize",
};

/// FMI 3.0's names.
pub const FMI3: Names = Names {
    state: "FMUState",
    size_function: "fmi3SerializedFMUStateSize",
};

/// GetFMUState: a copy of the instance's state; reuses `*state` if it is
/// one of this instance's.
///
/// # Safety
/// `state` NULL or valid for reads and writes.
pub unsafe fn get<M: Model>(
    inst: &mut Instance<M>,
    state: *mut *mut c_void,
    names: &Names,
) -> Result<Fmi2Status, FmuError> {
    // SAFETY: per the contract.
    inst.get_fmu_state(unsafe { out(state, names.state) }?)?;
    Ok(Fmi2Status::Ok)
}

/// SetFMUState: restores a state this instance saved (`state` is never
/// dereferenced unless it is one of this instance's).
pub fn set<M: Model>(
    inst: &mut Instance<M>,
    state: *mut c_void,
    names: &Names,
) -> Result<Fmi2Status, FmuError> {
    if state.is_null() {
        return Err(FmuError::NullArgument(names.state));
    }
    inst.set_fmu_state(state)
}

/// FreeFMUState: NULL (or `*state` NULL) is a no-op; `*state` is set to
/// NULL.
///
/// # Safety
/// `state` NULL or valid for reads and writes.
pub unsafe fn free<M: Model>(
    inst: &mut Instance<M>,
    state: *mut *mut c_void,
) -> Result<Fmi2Status, FmuError> {
    // SAFETY: per the contract.
    if state.is_null() || unsafe { (*state).is_null() } {
        return Ok(Fmi2Status::Ok);
    }
    // SAFETY: checked non-NULL; valid per the contract.
    let p = unsafe { *state };
    if !inst.free_fmu_state(p) {
        return Err(FmuStateError::Foreign(p as usize).into());
    }
    // SAFETY: as above.
    unsafe { *state = std::ptr::null_mut() };
    Ok(Fmi2Status::Ok)
}

/// SerializedFMUStateSize.
///
/// # Safety
/// `size` NULL or valid for writes.
pub unsafe fn size<M: Model>(
    inst: &mut Instance<M>,
    state: *mut c_void,
    size: *mut usize,
) -> Result<Fmi2Status, FmuError> {
    // SAFETY: per the contract.
    let size = unsafe { out(size, "size") }?;
    *size = inst.serialize_fmu_state(state)?.len();
    Ok(Fmi2Status::Ok)
}

/// SerializeFMUState: writes the bytes (`size` at least the size
/// function's answer).
///
/// # Safety
/// `bytes` NULL or valid for `size` writes.
pub unsafe fn serialize<M: Model>(
    inst: &mut Instance<M>,
    state: *mut c_void,
    bytes: *mut u8,
    size: usize,
    names: &Names,
) -> Result<Fmi2Status, FmuError> {
    let data = inst.serialize_fmu_state(state)?;
    if bytes.is_null() {
        return Err(FmuError::NullArgument("serializedState"));
    }
    if size < data.len() {
        return Err(FmuError::InvalidArgument(format!(
            "size {size} is too small: the state needs {} bytes ({})",
            data.len(),
            names.size_function
        )));
    }
    // SAFETY: per the contract (`size` >= the length written).
    let target = unsafe { slice_mut(bytes, data.len(), "serializedState") }?;
    target.copy_from_slice(&data);
    Ok(Fmi2Status::Ok)
}

/// DeserializeFMUState: checks the bytes and returns a new state.
///
/// # Safety
/// `bytes` NULL or valid for `size` reads, `state` NULL or for writes.
pub unsafe fn deserialize<M: Model>(
    inst: &mut Instance<M>,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
    names: &Names,
) -> Result<Fmi2Status, FmuError> {
    // SAFETY: per the contract.
    let slot = unsafe { out(state, names.state) }?;
    if bytes.is_null() {
        return Err(FmuError::NullArgument("serializedState"));
    }
    // SAFETY: per the contract.
    let data = unsafe { slice(bytes, size, "serializedState") }?;
    *slot = inst.deserialize_fmu_state(data)?;
    Ok(Fmi2Status::Ok)
}
