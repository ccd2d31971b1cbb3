//! The FMI 3.0 C functions, checked and caught: an instance is a handle looked up in a
//! registry (never a pointer the importer could leave dangling), every pointer and
//! length is checked before a slice is made of it, and every call runs under
//! `catch_unwind`, so nothing unwinds into the importer. A failure is logged through the
//! importer's logger and returned as its status.
//!
//! `export_fmu!` (in the FMU crate graphsim writes) defines the exported symbols over
//! these functions.
#![allow(unsafe_code, clippy::missing_safety_doc, clippy::too_many_arguments)]

use super::instance::{Definition, Failure, Instance, Kind, LogCallback, Logger, Outcome, Status};
use std::collections::BTreeMap;
use std::ffi::{CStr, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

type Handle = *mut c_void;

/// The live instances by handle. Handles are never reused, so a freed or made-up one is
/// refused rather than followed.
static INSTANCES: Mutex<BTreeMap<usize, Arc<Mutex<Instance>>>> = Mutex::new(BTreeMap::new());
static NEXT_HANDLE: AtomicUsize = AtomicUsize::new(1);

/// A handle (of an instance or an FMU state) never given out before.
fn fresh_handle() -> usize {
    NEXT_HANDLE.fetch_add(1, Ordering::Relaxed)
}

/// The longest array a call may pass (a bound on what a bad length could make us read).
const MAX_ARRAY: usize = 1 << 20;

fn registry() -> std::sync::MutexGuard<'static, BTreeMap<usize, Arc<Mutex<Instance>>>> {
    INSTANCES
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Runs `body` on the instance behind `handle`: an unknown handle is an error (there is
/// no logger to tell), a failure is logged, a panic is caught and ends the instance.
fn call(handle: Handle, function: &str, body: impl FnOnce(&mut Instance) -> Outcome) -> i32 {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let Some(instance) = registry().get(&handle.addr()).cloned() else {
            return Status::Error;
        };
        let Ok(mut instance) = instance.lock() else {
            return Status::Error;
        };
        if instance.broken {
            instance.logger.log(
                Status::Error,
                "logStatusError",
                &format!("{function}: the instance failed earlier and can only be freed"),
            );
            return Status::Error;
        }
        match catch_unwind(AssertUnwindSafe(|| body(&mut instance))) {
            Ok(Ok(())) => Status::Ok,
            Ok(Err(failure)) => {
                let category = match failure.status {
                    Status::Fatal => "logStatusFatal",
                    _ => "logStatusError",
                };
                let message = format!("{function}: {}", failure.message);
                instance.logger.log(failure.status, category, &message);
                failure.status
            }
            Err(panic) => {
                instance.broken = true;
                let message = format!("{function}: internal error: {}", panic_text(&*panic));
                instance
                    .logger
                    .log(Status::Fatal, "logStatusFatal", &message);
                Status::Fatal
            }
        }
    }));
    outcome.unwrap_or(Status::Fatal) as i32
}

fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".to_owned())
}

/// A slice the importer passed in.
unsafe fn input<'a, T>(pointer: *const T, len: usize, what: &str) -> Outcome<&'a [T]> {
    if len == 0 {
        return Ok(&[]);
    }
    checked(pointer.is_null(), len, what)?;
    // SAFETY: not null, and the importer owns `len` values there for the call (FMI 3.0).
    Ok(unsafe { std::slice::from_raw_parts(pointer, len) })
}

/// A slice the importer passed for the FMU to write.
unsafe fn output<'a, T>(pointer: *mut T, len: usize, what: &str) -> Outcome<&'a mut [T]> {
    if len == 0 {
        return Ok(&mut []);
    }
    checked(pointer.is_null(), len, what)?;
    // SAFETY: as for `input`, and the importer does not read it during the call.
    Ok(unsafe { std::slice::from_raw_parts_mut(pointer, len) })
}

fn checked(null: bool, len: usize, what: &str) -> Outcome {
    if null {
        return Err(Failure::error(format!("{what} is NULL but {len} values")));
    }
    if len > MAX_ARRAY {
        return Err(Failure::error(format!(
            "{what} has {len} values, more than any variable list of this FMU"
        )));
    }
    Ok(())
}

/// Writes one value through an out-pointer the importer gave (NULL is refused).
unsafe fn put<T>(pointer: *mut T, value: T, what: &str) -> Outcome {
    // SAFETY: as for `output`, one value.
    let slot = unsafe { output(pointer, 1, what) }?;
    slot[0] = value;
    Ok(())
}

unsafe fn text(pointer: *const c_char) -> Option<String> {
    if pointer.is_null() {
        return None;
    }
    // SAFETY: a NUL-terminated string the importer owns for the call (FMI 3.0).
    Some(
        unsafe { CStr::from_ptr(pointer) }
            .to_string_lossy()
            .into_owned(),
    )
}

// --- instances ------------------------------------------------------------------------

pub fn version() -> *const c_char {
    c"3.0".as_ptr()
}

/// `fmi3InstantiateModelExchange` and `fmi3InstantiateCoSimulation`: a handle, or NULL
/// with the reason logged.
pub unsafe fn instantiate(
    definition: &'static Definition,
    name: *const c_char,
    token: *const c_char,
    logging_on: u8,
    environment: *mut c_void,
    log: Option<LogCallback>,
    kind: Kind,
) -> Handle {
    let made = catch_unwind(AssertUnwindSafe(|| {
        let logger = Logger {
            callback: log,
            environment: environment.expose_provenance(),
            on: logging_on != 0,
        };
        // SAFETY: strings the importer passes for the call.
        let (name, token) = unsafe { (text(name), text(token)) };
        let name = name.unwrap_or_else(|| "graphsim".to_owned());
        let refused = |logger: &Logger, message: String| {
            logger.log(Status::Error, "logStatusError", &message);
            std::ptr::null_mut()
        };
        if token.as_deref() != Some(definition.token) {
            let message = format!(
                "instance {name}: the instantiation token {token:?} is not this FMU's ({}): the binary and the model description do not belong together",
                definition.token
            );
            return refused(&logger, message);
        }
        let offered = match kind {
            Kind::ModelExchange => definition.interfaces.model_exchange,
            Kind::CoSimulation { .. } => definition.interfaces.co_simulation,
        };
        if !offered {
            let message = format!("instance {name}: this FMU was exported without {kind:?}");
            return refused(&logger, message);
        }
        match Instance::new(definition, name.clone(), kind, logger) {
            Ok(instance) => {
                let handle = fresh_handle();
                registry().insert(handle, Arc::new(Mutex::new(instance)));
                std::ptr::without_provenance_mut(handle)
            }
            Err(failure) => refused(&logger, format!("instance {name}: {}", failure.message)),
        }
    }));
    made.unwrap_or(std::ptr::null_mut())
}

/// `fmi3InstantiateScheduledExecution`: this FMU has no scheduled-execution interface.
pub unsafe fn instantiate_scheduled(environment: *mut c_void, log: Option<LogCallback>) -> Handle {
    let logger = Logger {
        callback: log,
        environment: environment.expose_provenance(),
        on: true,
    };
    let _ = catch_unwind(AssertUnwindSafe(|| {
        logger.log(
            Status::Error,
            "logStatusError",
            "fmi3InstantiateScheduledExecution: graphsim FMUs offer model exchange and co-simulation",
        )
    }));
    std::ptr::null_mut()
}

pub fn free(handle: Handle) {
    let _ = catch_unwind(AssertUnwindSafe(|| registry().remove(&handle.addr())));
}

pub unsafe fn set_debug_logging(handle: Handle, on: u8) -> i32 {
    call(handle, "fmi3SetDebugLogging", |i| {
        i.logger.on = on != 0;
        Ok(())
    })
}

pub fn enter_initialization(
    handle: Handle,
    tolerance_defined: u8,
    tolerance: f64,
    start: f64,
    stop_defined: u8,
    stop: f64,
) -> i32 {
    call(handle, "fmi3EnterInitializationMode", |i| {
        i.enter_initialization(
            (tolerance_defined != 0).then_some(tolerance),
            start,
            (stop_defined != 0).then_some(stop),
        )
    })
}

pub fn exit_initialization(handle: Handle) -> i32 {
    call(
        handle,
        "fmi3ExitInitializationMode",
        Instance::exit_initialization,
    )
}

pub fn enter_event_mode(handle: Handle) -> i32 {
    call(handle, "fmi3EnterEventMode", Instance::enter_event_mode)
}

pub fn terminate(handle: Handle) -> i32 {
    call(handle, "fmi3Terminate", Instance::terminate)
}

pub fn reset(handle: Handle) -> i32 {
    call(handle, "fmi3Reset", Instance::reset)
}

/// A function of the standard this FMU does not provide (clocks, FMU states,
/// configuration mode, ...). Declared with only the instance in `export_fmu!`: the C
/// calling conventions FMUs run under leave extra arguments to the caller.
pub fn unsupported(handle: Handle, function: &str) -> i32 {
    call(handle, function, |_| {
        Err(Failure::error(
            "not provided by graphsim FMUs (see the capability flags of modelDescription.xml)",
        ))
    })
}

// --- values ---------------------------------------------------------------------------

pub unsafe fn get_float64(
    handle: Handle,
    vrs: *const u32,
    nvr: usize,
    values: *mut f64,
    nvalues: usize,
) -> i32 {
    call(handle, "fmi3GetFloat64", |i| {
        // SAFETY: the importer's arrays for this call.
        let (vrs, values) = unsafe {
            (
                input(vrs, nvr, "valueReferences")?,
                output(values, nvalues, "values")?,
            )
        };
        i.get_float64(vrs, values)
    })
}

pub unsafe fn set_float64(
    handle: Handle,
    vrs: *const u32,
    nvr: usize,
    values: *const f64,
    nvalues: usize,
) -> i32 {
    call(handle, "fmi3SetFloat64", |i| {
        // SAFETY: the importer's arrays for this call.
        let (vrs, values) = unsafe {
            (
                input(vrs, nvr, "valueReferences")?,
                input(values, nvalues, "values")?,
            )
        };
        i.set_float64(vrs, values)
    })
}

pub unsafe fn get_int32(
    handle: Handle,
    vrs: *const u32,
    nvr: usize,
    values: *mut i32,
    nvalues: usize,
) -> i32 {
    call(handle, "fmi3GetInt32", |i| {
        // SAFETY: the importer's arrays for this call.
        let (vrs, values) = unsafe {
            (
                input(vrs, nvr, "valueReferences")?,
                output(values, nvalues, "values")?,
            )
        };
        i.get_int32(vrs, values)
    })
}

pub unsafe fn get_int64(
    handle: Handle,
    vrs: *const u32,
    nvr: usize,
    values: *mut i64,
    nvalues: usize,
) -> i32 {
    call(handle, "fmi3GetInt64", |i| {
        // SAFETY: the importer's arrays for this call.
        let (vrs, values) = unsafe {
            (
                input(vrs, nvr, "valueReferences")?,
                output(values, nvalues, "values")?,
            )
        };
        i.get_int64(vrs, values)
    })
}

pub unsafe fn set_int64(
    handle: Handle,
    vrs: *const u32,
    nvr: usize,
    values: *const i64,
    nvalues: usize,
) -> i32 {
    call(handle, "fmi3SetInt64", |i| {
        // SAFETY: the importer's arrays for this call.
        let (vrs, values) = unsafe {
            (
                input(vrs, nvr, "valueReferences")?,
                input(values, nvalues, "values")?,
            )
        };
        i.set_int64(vrs, values)
    })
}

/// Get or set of a type the FMU has no variables of: an empty list is fine, any value
/// reference is an error.
pub unsafe fn no_variables_of_type(
    handle: Handle,
    function: &str,
    vrs: *const u32,
    nvr: usize,
) -> i32 {
    call(handle, function, |i| {
        // SAFETY: the importer's array for this call.
        let vrs = unsafe { input(vrs, nvr, "valueReferences")? };
        match vrs.first() {
            None => Ok(()),
            Some(vr) => Err(Failure::error(format!(
                "value reference {vr}: {} has no variables of this type",
                i.name
            ))),
        }
    })
}

// --- events and model exchange ----------------------------------------------------------

pub unsafe fn update_discrete_states(
    handle: Handle,
    need_update: *mut bool,
    terminate: *mut bool,
    nominals_changed: *mut bool,
    values_changed: *mut bool,
    next_event_defined: *mut bool,
    next_event: *mut f64,
) -> i32 {
    call(handle, "fmi3UpdateDiscreteStates", |i| {
        let update = i.update_discrete_states()?;
        // SAFETY: the importer's out-pointers for this call.
        unsafe {
            put(need_update, false, "discreteStatesNeedUpdate")?;
            put(terminate, false, "terminateSimulation")?;
            put(nominals_changed, false, "nominalsOfContinuousStatesChanged")?;
            put(
                values_changed,
                update.values_changed,
                "valuesOfContinuousStatesChanged",
            )?;
            put(
                next_event_defined,
                update.next_event.is_some(),
                "nextEventTimeDefined",
            )?;
            put(
                next_event,
                update.next_event.unwrap_or(0.0),
                "nextEventTime",
            )?;
        }
        Ok(())
    })
}

pub fn enter_continuous_time(handle: Handle) -> i32 {
    call(
        handle,
        "fmi3EnterContinuousTimeMode",
        Instance::enter_continuous_time,
    )
}

pub unsafe fn completed_integrator_step(
    handle: Handle,
    enter_event_mode: *mut bool,
    terminate: *mut bool,
) -> i32 {
    call(handle, "fmi3CompletedIntegratorStep", |_| {
        // SAFETY: the importer's out-pointers for this call.
        unsafe {
            put(enter_event_mode, false, "enterEventMode")?;
            put(terminate, false, "terminateSimulation")
        }
    })
}

pub fn set_time(handle: Handle, t: f64) -> i32 {
    call(handle, "fmi3SetTime", |i| i.set_time(t))
}

pub unsafe fn set_continuous_states(handle: Handle, x: *const f64, n: usize) -> i32 {
    call(handle, "fmi3SetContinuousStates", |i| {
        // SAFETY: the importer's array for this call.
        i.set_continuous_states(unsafe { input(x, n, "continuousStates")? })
    })
}

/// The ME functions that fill one array of the states' or indicators' length.
#[derive(Debug, Clone, Copy)]
pub enum Vector {
    States,
    Derivatives,
    EventIndicators,
    Nominals,
}

pub unsafe fn get_vector(handle: Handle, which: Vector, out: *mut f64, n: usize) -> i32 {
    let function = match which {
        Vector::States => "fmi3GetContinuousStates",
        Vector::Derivatives => "fmi3GetContinuousStateDerivatives",
        Vector::EventIndicators => "fmi3GetEventIndicators",
        Vector::Nominals => "fmi3GetNominalsOfContinuousStates",
    };
    call(handle, function, |i| {
        // SAFETY: the importer's array for this call.
        let out = unsafe { output(out, n, "the values")? };
        match which {
            Vector::States => i.continuous_states(out),
            Vector::Derivatives => i.derivatives(out),
            Vector::EventIndicators => i.event_indicators(out),
            Vector::Nominals => {
                i.expect_states(out.len())?;
                out.fill(1.0);
                Ok(())
            }
        }
    })
}

pub unsafe fn get_count(handle: Handle, indicators: bool, out: *mut usize) -> i32 {
    let function = if indicators {
        "fmi3GetNumberOfEventIndicators"
    } else {
        "fmi3GetNumberOfContinuousStates"
    };
    call(handle, function, |i| {
        let n = if indicators {
            i.indicator_count()
        } else {
            i.state_count()
        };
        // SAFETY: the importer's out-pointer for this call.
        unsafe { put(out, n, "the count") }
    })
}

// --- co-simulation ------------------------------------------------------------------------

pub fn enter_step_mode(handle: Handle) -> i32 {
    call(handle, "fmi3EnterStepMode", Instance::enter_step_mode)
}

pub unsafe fn do_step(
    handle: Handle,
    t: f64,
    h: f64,
    event_handling_needed: *mut bool,
    terminate: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> i32 {
    call(handle, "fmi3DoStep", |i| {
        let step = i.do_step(t, h);
        let (early, last) = step
            .as_ref()
            .map_or((false, t), |s| (s.early_return, s.last_time));
        // SAFETY: the importer's out-pointers for this call.
        unsafe {
            put(event_handling_needed, false, "eventHandlingNeeded")?;
            put(terminate, false, "terminateSimulation")?;
            put(early_return, early, "earlyReturn")?;
            put(last_successful_time, last, "lastSuccessfulTime")?;
        }
        step.map(|_| ())
    })
}

// --- partial derivatives ------------------------------------------------------------------

pub unsafe fn derivative(
    handle: Handle,
    adjoint: bool,
    unknowns: *const u32,
    n_unknowns: usize,
    knowns: *const u32,
    n_knowns: usize,
    seed: *const f64,
    n_seed: usize,
    sensitivity: *mut f64,
    n_sensitivity: usize,
) -> i32 {
    let function = if adjoint {
        "fmi3GetAdjointDerivative"
    } else {
        "fmi3GetDirectionalDerivative"
    };
    call(handle, function, |i| {
        // SAFETY: the importer's arrays for this call.
        let (unknowns, knowns, seed, sensitivity) = unsafe {
            (
                input(unknowns, n_unknowns, "unknowns")?,
                input(knowns, n_knowns, "knowns")?,
                input(seed, n_seed, "seed")?,
                output(sensitivity, n_sensitivity, "sensitivity")?,
            )
        };
        if adjoint {
            i.adjoint_derivative(unknowns, knowns, seed, sensitivity)
        } else {
            i.directional_derivative(unknowns, knowns, seed, sensitivity)
        }
    })
}

// --- FMU states ---------------------------------------------------------------------------

/// `fmi3GetFMUState`: the instance's state saved under the handle in `*state` (a new
/// handle where that is NULL or not one of this instance's).
pub unsafe fn get_state(handle: Handle, state: *mut *mut c_void) -> i32 {
    call(handle, "fmi3GetFMUState", |i| {
        // SAFETY: the importer's out-pointer for this call.
        let slot = unsafe { output(state, 1, "FMUState")? };
        let held = slot[0].addr();
        let id = if i.snapshots.contains_key(&held) {
            held
        } else {
            fresh_handle()
        };
        let snapshot = i.snapshot();
        i.snapshots.insert(id, snapshot);
        slot[0] = std::ptr::without_provenance_mut(id);
        Ok(())
    })
}

fn saved(i: &Instance, state: *mut c_void) -> Outcome<&super::instance::Snapshot> {
    i.snapshots.get(&state.addr()).ok_or_else(|| {
        Failure::error("the FMUState is not one this instance gave out, or it was freed")
    })
}

pub fn set_state(handle: Handle, state: *mut c_void) -> i32 {
    call(handle, "fmi3SetFMUState", |i| {
        let snapshot = saved(i, state)?.clone();
        i.restore(&snapshot)
    })
}

pub unsafe fn free_state(handle: Handle, state: *mut *mut c_void) -> i32 {
    call(handle, "fmi3FreeFMUState", |i| {
        // SAFETY: the importer's pointer to its handle, for this call.
        let slot = unsafe { output(state, 1, "FMUState")? };
        if slot[0].is_null() {
            return Ok(());
        }
        saved(i, slot[0])?;
        i.snapshots.remove(&slot[0].addr());
        slot[0] = std::ptr::null_mut();
        Ok(())
    })
}

pub unsafe fn serialized_size(handle: Handle, state: *mut c_void, size: *mut usize) -> i32 {
    call(handle, "fmi3SerializedFMUStateSize", |i| {
        let bytes = i.serialize(saved(i, state)?).len();
        // SAFETY: the importer's out-pointer for this call.
        unsafe { put(size, bytes, "size") }
    })
}

pub unsafe fn serialize_state(
    handle: Handle,
    state: *mut c_void,
    bytes: *mut u8,
    size: usize,
) -> i32 {
    call(handle, "fmi3SerializeFMUState", |i| {
        let serialized = i.serialize(saved(i, state)?);
        if serialized.len() != size {
            return Err(Failure::error(format!(
                "the state takes {} bytes, not {size} (fmi3SerializedFMUStateSize says how many)",
                serialized.len()
            )));
        }
        // SAFETY: the importer's buffer of `size` bytes for this call.
        unsafe { output(bytes, size, "serializedState")? }.copy_from_slice(&serialized);
        Ok(())
    })
}

pub unsafe fn deserialize_state(
    handle: Handle,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> i32 {
    call(handle, "fmi3DeserializeFMUState", |i| {
        // SAFETY: the importer's buffer and out-pointer for this call.
        let (bytes, slot) = unsafe {
            (
                input(bytes, size, "serializedState")?,
                output(state, 1, "FMUState")?,
            )
        };
        let snapshot = i.deserialize(bytes)?;
        let id = fresh_handle();
        i.snapshots.insert(id, snapshot);
        slot[0] = std::ptr::without_provenance_mut(id);
        Ok(())
    })
}
