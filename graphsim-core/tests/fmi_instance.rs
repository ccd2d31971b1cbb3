//! The FMU runtime on a system of its own, through the same C functions an importer
//! calls: a mode switch that never settles is chattering, reported as `fmi3Error` with
//! the reason in the importer's log.
#![allow(unsafe_code)]

use graphsim_core::VariableKind;
use graphsim_core::equations::{Direction, StateVariable};
use graphsim_core::fmi::{Definition, Interfaces, Kind, abi};
use graphsim_core::sim::{GuardInfo, HybridSystem, ModeInfo, SystemError};
use std::ffi::{c_char, c_void};
use std::sync::Mutex;

/// Two modes, each with a guard past its surface wherever the system is: entering
/// either leaves it at once, for ever.
struct Flip {
    modes: Vec<ModeInfo>,
    names: Vec<String>,
}

fn flip() -> Box<dyn HybridSystem + Send> {
    let state = || vec![StateVariable::new("x", "1", VariableKind::Across)];
    let mode = |name: &str, to: &str| {
        ModeInfo::new(
            format!("s={name}"),
            vec![("s".to_owned(), name.to_owned())],
            state(),
            vec![GuardInfo::new("s", to, Direction::Rising)],
        )
    };
    Box::new(Flip {
        modes: vec![mode("a", "b"), mode("b", "a")],
        names: vec!["x".to_owned()],
    })
}

impl HybridSystem for Flip {
    fn modes(&self) -> &[ModeInfo] {
        &self.modes
    }
    fn parameter_names(&self) -> &[String] {
        &[]
    }
    fn parameters(&self) -> &[f64] {
        &[]
    }
    fn set_parameters(&mut self, _: &[f64]) -> Result<(), SystemError> {
        Ok(())
    }
    fn output_names(&self) -> &[String] {
        &self.names
    }
    fn input_names(&self) -> &[String] {
        &[]
    }
    fn rate(
        &mut self,
        _: usize,
        _: f64,
        _: &[f64],
        _: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), SystemError> {
        qdot[0] = 1.0;
        Ok(())
    }
    fn outputs(
        &mut self,
        _: usize,
        _: f64,
        q: &[f64],
        _: &[f64],
        _: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        out[0] = q[0];
        out[1] = 1.0;
        Ok(())
    }
}

static FLIP: Definition = Definition {
    token: "{flip}",
    interfaces: Interfaces {
        model_exchange: true,
        co_simulation: true,
    },
    make: flip,
    origin: "flip.toml",
    model: "",
    scenario: None,
    bake_inputs: false,
};

static LOG: Mutex<Vec<(i32, String)>> = Mutex::new(Vec::new());

extern "C" fn logger(_: *mut c_void, status: i32, _: *const c_char, message: *const c_char) {
    let message = unsafe { std::ffi::CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    LOG.lock().unwrap().push((status, message));
}

#[test]
fn a_switch_that_never_settles_is_chattering_and_an_error() {
    let handle = unsafe {
        abi::instantiate(
            &FLIP,
            c"flip".as_ptr(),
            c"{flip}".as_ptr(),
            0,
            std::ptr::null_mut(),
            Some(logger),
            Kind::ModelExchange,
        )
    };
    assert!(!handle.is_null());
    assert_eq!(abi::enter_initialization(handle, 0, 0.0, 0.0, 0, 0.0), 0);
    assert_eq!(abi::exit_initialization(handle), 3);
    let log = LOG.lock().unwrap().clone();
    let (status, message) = log.last().expect("a logged reason");
    assert_eq!(*status, 3);
    assert!(
        message.starts_with(
            "fmi3ExitInitializationMode: chattering at t = 0: 9 mode switches without time advancing"
        ),
        "{message}"
    );
    abi::free(handle);
}
