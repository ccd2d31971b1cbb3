//! The FMI 3.0 runtime of graphsim's FMUs: a generated simulator behind the FMI 3.0 C
//! API, for model exchange and co-simulation.
//!
//! [`Layout`] gives every variable its value reference; [`Instance`] is the state
//! machine (values, events and mode switches as graphsim's runner makes them, a
//! co-simulation step with graphsim's integrator, directional and adjoint derivatives);
//! [`abi`] checks what crosses the C boundary. An FMU crate (written by
//! `graphsim_codegen::fmu`) is its generated simulator, one [`Definition`] and
//! [`export_fmu!`](crate::export_fmu). Nothing here links symbolica.

pub mod abi;
mod instance;
mod layout;

pub use instance::{
    Definition, DiscreteUpdate, Failure, Instance, Interfaces, Kind, LogCallback, Logger, Outcome,
    Phase, Snapshot, Status, StepOutcome,
};
pub use layout::{Layout, METHODS, Role, SolverSetting};

/// Defines the FMI 3.0 C functions of an FMU crate over its [`Definition`] (a `static`).
///
/// ```ignore
/// static DEFINITION: graphsim_core::fmi::Definition = /* ... */;
/// graphsim_core::export_fmu!(DEFINITION);
/// ```
#[macro_export]
macro_rules! export_fmu {
    ($definition:path) => {
        const _: () = {
            use std::ffi::{c_char, c_void};
            use $crate::fmi::abi;
            type Log = Option<$crate::fmi::LogCallback>;
            const ME: $crate::fmi::Kind = $crate::fmi::Kind::ModelExchange;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3GetVersion() -> *const c_char {
                abi::version()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetDebugLogging(i: *mut c_void, on: u8) -> i32 {
                unsafe { abi::set_debug_logging(i, on) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                name: *const c_char, token: *const c_char, _resources: *const c_char,
                _visible: u8, logging: u8, env: *mut c_void, log: Log,
            ) -> *mut c_void {
                unsafe { abi::instantiate(&$definition, name, token, logging, env, log, ME) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: *const c_char, token: *const c_char, _resources: *const c_char,
                _visible: u8, logging: u8, event_mode_used: u8, early_return_allowed: u8,
                _required: *const u32, _n_required: usize, env: *mut c_void, log: Log,
                _intermediate_update: *mut c_void,
            ) -> *mut c_void {
                let kind = $crate::fmi::Kind::CoSimulation {
                    event_mode_used: event_mode_used != 0,
                    early_return_allowed: early_return_allowed != 0,
                };
                unsafe { abi::instantiate(&$definition, name, token, logging, env, log, kind) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                _name: *const c_char, _token: *const c_char, _resources: *const c_char,
                _visible: u8, _logging: u8, env: *mut c_void, log: Log,
            ) -> *mut c_void {
                unsafe { abi::instantiate_scheduled(env, log) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3FreeInstance(i: *mut c_void) {
                abi::free(i)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3EnterInitializationMode(
                i: *mut c_void, tolerance_defined: u8, tolerance: f64, start: f64,
                stop_defined: u8, stop: f64,
            ) -> i32 {
                abi::enter_initialization(i, tolerance_defined, tolerance, start, stop_defined, stop)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3ExitInitializationMode(i: *mut c_void) -> i32 {
                abi::exit_initialization(i)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3EnterEventMode(i: *mut c_void) -> i32 {
                abi::enter_event_mode(i)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3Terminate(i: *mut c_void) -> i32 {
                abi::terminate(i)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3Reset(i: *mut c_void) -> i32 {
                abi::reset(i)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFloat64(
                i: *mut c_void, vrs: *const u32, nvr: usize, values: *mut f64, n: usize,
            ) -> i32 {
                unsafe { abi::get_float64(i, vrs, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFloat64(
                i: *mut c_void, vrs: *const u32, nvr: usize, values: *const f64, n: usize,
            ) -> i32 {
                unsafe { abi::set_float64(i, vrs, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt32(
                i: *mut c_void, vrs: *const u32, nvr: usize, values: *mut i32, n: usize,
            ) -> i32 {
                unsafe { abi::get_int32(i, vrs, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt64(
                i: *mut c_void, vrs: *const u32, nvr: usize, values: *mut i64, n: usize,
            ) -> i32 {
                unsafe { abi::get_int64(i, vrs, nvr, values, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt64(
                i: *mut c_void, vrs: *const u32, nvr: usize, values: *const i64, n: usize,
            ) -> i32 {
                unsafe { abi::set_int64(i, vrs, nvr, values, n) }
            }
            $crate::export_fmu!(@typeless
                fmi3GetFloat32 fmi3SetFloat32 fmi3GetInt8 fmi3SetInt8 fmi3GetUInt8
                fmi3SetUInt8 fmi3GetInt16 fmi3SetInt16 fmi3GetUInt16 fmi3SetUInt16
                fmi3SetInt32 fmi3GetUInt32 fmi3SetUInt32 fmi3GetUInt64 fmi3SetUInt64
                fmi3GetBoolean fmi3SetBoolean fmi3GetString fmi3SetString fmi3GetBinary
                fmi3SetBinary fmi3GetClock fmi3SetClock
            );
            $crate::export_fmu!(@unsupported
                fmi3GetNumberOfVariableDependencies fmi3GetVariableDependencies
                fmi3EnterConfigurationMode
                fmi3ExitConfigurationMode fmi3GetIntervalDecimal fmi3GetIntervalFraction
                fmi3GetShiftDecimal fmi3GetShiftFraction fmi3SetIntervalDecimal
                fmi3SetIntervalFraction fmi3SetShiftDecimal fmi3SetShiftFraction
                fmi3EvaluateDiscreteStates fmi3GetOutputDerivatives
                fmi3ActivateModelPartition
            );
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFMUState(i: *mut c_void, state: *mut *mut c_void) -> i32 {
                unsafe { abi::get_state(i, state) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3SetFMUState(i: *mut c_void, state: *mut c_void) -> i32 {
                abi::set_state(i, state)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeFMUState(i: *mut c_void, state: *mut *mut c_void) -> i32 {
                unsafe { abi::free_state(i, state) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                i: *mut c_void, state: *mut c_void, size: *mut usize,
            ) -> i32 {
                unsafe { abi::serialized_size(i, state, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                i: *mut c_void, state: *mut c_void, bytes: *mut u8, size: usize,
            ) -> i32 {
                unsafe { abi::serialize_state(i, state, bytes, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                i: *mut c_void, bytes: *const u8, size: usize, state: *mut *mut c_void,
            ) -> i32 {
                unsafe { abi::deserialize_state(i, bytes, size, state) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
                i: *mut c_void, unknowns: *const u32, n_unknowns: usize, knowns: *const u32,
                n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64,
                n_sensitivity: usize,
            ) -> i32 {
                unsafe {
                    abi::derivative(i, false, unknowns, n_unknowns, knowns, n_knowns, seed,
                        n_seed, sensitivity, n_sensitivity)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(
                i: *mut c_void, unknowns: *const u32, n_unknowns: usize, knowns: *const u32,
                n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64,
                n_sensitivity: usize,
            ) -> i32 {
                unsafe {
                    abi::derivative(i, true, unknowns, n_unknowns, knowns, n_knowns, seed,
                        n_seed, sensitivity, n_sensitivity)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
                i: *mut c_void, need_update: *mut bool, terminate: *mut bool,
                nominals_changed: *mut bool, values_changed: *mut bool,
                next_event_defined: *mut bool, next_event: *mut f64,
            ) -> i32 {
                unsafe {
                    abi::update_discrete_states(i, need_update, terminate, nominals_changed,
                        values_changed, next_event_defined, next_event)
                }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3EnterContinuousTimeMode(i: *mut c_void) -> i32 {
                abi::enter_continuous_time(i)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
                i: *mut c_void, _no_set_state_prior: u8, enter_event_mode: *mut bool,
                terminate: *mut bool,
            ) -> i32 {
                unsafe { abi::completed_integrator_step(i, enter_event_mode, terminate) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3SetTime(i: *mut c_void, t: f64) -> i32 {
                abi::set_time(i, t)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetContinuousStates(
                i: *mut c_void, x: *const f64, n: usize,
            ) -> i32 {
                unsafe { abi::set_continuous_states(i, x, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
                i: *mut c_void, out: *mut f64, n: usize,
            ) -> i32 {
                unsafe { abi::get_vector(i, abi::Vector::Derivatives, out, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetEventIndicators(
                i: *mut c_void, out: *mut f64, n: usize,
            ) -> i32 {
                unsafe { abi::get_vector(i, abi::Vector::EventIndicators, out, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStates(
                i: *mut c_void, out: *mut f64, n: usize,
            ) -> i32 {
                unsafe { abi::get_vector(i, abi::Vector::States, out, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
                i: *mut c_void, out: *mut f64, n: usize,
            ) -> i32 {
                unsafe { abi::get_vector(i, abi::Vector::Nominals, out, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
                i: *mut c_void, n: *mut usize,
            ) -> i32 {
                unsafe { abi::get_count(i, true, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
                i: *mut c_void, n: *mut usize,
            ) -> i32 {
                unsafe { abi::get_count(i, false, n) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3EnterStepMode(i: *mut c_void) -> i32 {
                abi::enter_step_mode(i)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DoStep(
                i: *mut c_void, t: f64, h: f64, _no_set_state_prior: u8,
                event_handling_needed: *mut bool, terminate: *mut bool,
                early_return: *mut bool, last_successful_time: *mut f64,
            ) -> i32 {
                unsafe {
                    abi::do_step(i, t, h, event_handling_needed, terminate, early_return,
                        last_successful_time)
                }
            }
        };
    };
    (@typeless $($function:ident)*) => {
        $(
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $function(
                i: *mut std::ffi::c_void, vrs: *const u32, nvr: usize,
            ) -> i32 {
                unsafe { $crate::fmi::abi::no_variables_of_type(i, stringify!($function), vrs, nvr) }
            }
        )*
    };
    (@unsupported $($function:ident)*) => {
        $(
            #[unsafe(no_mangle)]
            pub extern "C" fn $function(i: *mut std::ffi::c_void) -> i32 {
                $crate::fmi::abi::unsupported(i, stringify!($function))
            }
        )*
    };
}
