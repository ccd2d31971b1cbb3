//! `graphsim fmu`: FMUs exported by the CLI, checked by FMPy (an independent FMI 3.0
//! importer, `tests/fmpy/check_fmus.py`) against graphsim's own runs, and driven through
//! the C API from Rust.
//!
//! FMPy comes from the Python environment `.ci/run` makes (`.venv` at the repository
//! root, or `GRAPHSIM_PYTHON`).
#![allow(unsafe_code)]

mod common;

use common::root;
use graphsim_core::sim::{HybridSystem, Overrides, Run};
use graphsim_core::{InputFunction, Model};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Where the FMUs go, and the FMU crates are built (kept between runs: graphsim-core is
/// compiled for them once).
fn work_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("fmu-export")
}

struct Exports {
    plain: PathBuf,
    paper_forward: PathBuf,
    engine_braking: PathBuf,
    msd: PathBuf,
    msd_started: PathBuf,
    rlc: PathBuf,
    user_file: PathBuf,
    /// A model of components: its variables have FMI's structured names.
    components: PathBuf,
}

/// Exports every FMU the tests use, once per process.
fn exports() -> &'static Exports {
    static EXPORTS: OnceLock<Exports> = OnceLock::new();
    EXPORTS.get_or_init(|| {
        let dir = work_dir();
        std::fs::create_dir_all(&dir).unwrap();
        let export = |model: &str, file: &str, extra: &[&str]| {
            let out = dir.join(file);
            let build = dir.join("build");
            let mut args = vec![
                "fmu",
                model,
                "-o",
                out.to_str().unwrap(),
                "--build-dir",
                build.to_str().unwrap(),
            ];
            args.extend_from_slice(extra);
            let output = common::run(&args);
            assert!(
                output.status.success(),
                "graphsim {args:?}: {}",
                String::from_utf8_lossy(&output.stderr)
            );
            out
        };
        let user_model = root().join("tests/build-script-example/dc_motor.toml");
        Exports {
            plain: export("torque_converter", "tc_plain.fmu", &[]),
            paper_forward: export(
                "torque_converter",
                "tc.fmu",
                &["--scenario", "paper-forward"],
            ),
            engine_braking: export(
                "torque_converter",
                "tc_braking.fmu",
                &["--scenario", "engine-braking", "--interface", "me"],
            ),
            msd: export("rotational_msd", "msd.fmu", &["--scenario", "step"]),
            msd_started: export(
                "rotational_msd",
                "msd_started.fmu",
                &[
                    "--scenario",
                    "step",
                    "--param",
                    "k=25",
                    "--initial",
                    "omega=0.5",
                    "--t-end",
                    "4",
                ],
            ),
            rlc: export(
                "rlc_network",
                "rlc.fmu",
                &["--scenario", "switch-on", "--bake-inputs"],
            ),
            user_file: export(user_model.to_str().unwrap(), "dc_motor.fmu", &[]),
            components: export(
                components_model().to_str().unwrap(),
                "two_disks.fmu",
                &["--scenario", "spin-up", "--bake-inputs"],
            ),
        }
    })
}

fn components_model() -> PathBuf {
    root().join("models/components/two_disks.toml")
}

/// The model of components run by graphsim on the interpreted path, on a grid.
fn components_run() -> (Model, Run) {
    let model = graphsim_core::read_model_file(&components_model())
        .model
        .unwrap();
    let run = graphsim_symbolic::interpreted(&model)
        .unwrap()
        .run_with(
            "spin-up",
            &Overrides::new().tolerances(1e-11, 1e-13).output_step(0.01),
        )
        .unwrap();
    (model, run)
}

fn python() -> PathBuf {
    common::python_with("fmpy", "tests/fmpy/requirements.txt")
}

fn tight() -> Overrides {
    Overrides::new().tolerances(1e-10, 1e-12)
}

/// A scenario's inputs as the rows of an FMPy input table (time, then each input), up
/// to `t_end`: ramps by their corners, steps as two rows at one time.
fn signal(model: &Model, scenario: &str, t_end: f64) -> (Vec<String>, Vec<Vec<f64>>) {
    let scenario = model.scenarios.iter().find(|s| s.name == scenario).unwrap();
    let names: Vec<String> = scenario.inputs.iter().map(|(n, _)| n.clone()).collect();
    let mut times = vec![0.0, t_end];
    for (_, f) in &scenario.inputs {
        match *f {
            InputFunction::Ramp {
                start, duration, ..
            } => times.extend([start, start + duration]),
            InputFunction::Step { at, .. } => times.extend([at, at]),
            _ => {}
        }
    }
    times.sort_by(f64::total_cmp);
    let value = |f: &InputFunction, t: f64, after: bool| match *f {
        InputFunction::Constant(x) => x,
        InputFunction::Ramp {
            from,
            to,
            start,
            duration,
        } => from + (to - from) * ((t - start) / duration).clamp(0.0, 1.0),
        InputFunction::Step {
            before,
            after: a,
            at,
        } => {
            if t > at || (t == at && after) {
                a
            } else {
                before
            }
        }
        _ => panic!("an input the table cannot show"),
    };
    let rows = times
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let after = k > 0 && times[k - 1] == t;
            std::iter::once(t)
                .chain(scenario.inputs.iter().map(|(_, f)| value(f, t, after)))
                .collect()
        })
        .collect();
    (names, rows)
}

fn switches(run: &Run, element: &str) -> Vec<f64> {
    run.events()
        .iter()
        .filter(|e| e.element.as_deref() == Some(element))
        .map(|e| e.t)
        .collect()
}

fn grid_case(
    name: &str,
    fmu: &Path,
    (run, step): (&Run, f64),
    model: &Model,
    signal_of: Option<&str>,
) -> Value {
    let t_end = *run.time().last().unwrap();
    let (names, rows) = signal_of.map_or((Vec::new(), Vec::new()), |s| signal(model, s, t_end));
    let system_states = [
        "omega",
        "tau_k",
        "u_C",
        "i_L",
        "first.omega",
        "second.twist",
    ];
    let outputs: serde_json::Map<String, Value> = run
        .output_names()
        .iter()
        .filter(|n| system_states.contains(&n.as_str()))
        .map(|n| (n.clone(), json!(run.output(n).unwrap())))
        .collect();
    json!({
        "name": name, "fmu": fmu, "t_end": t_end, "step": step,
        "t": run.time(), "outputs": outputs, "inputs": rows, "input_names": names,
    })
}

fn references() -> Value {
    use graphsim_generated::{rlc_network, rotational_msd, torque_converter};
    let fmus = exports();
    let tc = torque_converter::model().unwrap();
    let forward = torque_converter::run_with("paper-forward", &tight()).unwrap();
    let unlock = switches(&forward, "22")[0];
    let at_unlock = forward.time().iter().position(|&t| t == unlock).unwrap();
    let stop_time = *forward.time().last().unwrap();
    let (names, rows) = signal(tc, "paper-forward", stop_time);
    let finals: serde_json::Map<String, Value> = ["omega_p", "omega_t", "omega_s", "Q"]
        .iter()
        .map(|n| (n.to_string(), json!(forward.final_value(n).unwrap())))
        .collect();
    let braking = torque_converter::run_with("engine-braking", &tight()).unwrap();
    let (braking_names, braking_rows) = signal(tc, "engine-braking", 3.0);
    let msd = rotational_msd::run_with(
        "step",
        &Overrides::new().tolerances(1e-11, 1e-13).output_step(0.01),
    )
    .unwrap();
    let rlc = rlc_network::run_with(
        "switch-on",
        &Overrides::new()
            .tolerances(1e-11, 1e-13)
            .output_step(0.0002),
    )
    .unwrap();
    // Three states in each of the four modes (the initial mode settles from the
    // scenario's, locked and forward, as the runner's would).
    let starts: Vec<Value> = [
        [280.0, 0.0, 0.0, 0.13, 200.0, -500.0],
        [300.0, 120.0, 0.0, 0.09, 200.0, -500.0],
        [500.0, 0.0, 0.0, 0.13, -30.0, 100.0],
        [280.0, 250.0, 0.0, 0.03, 200.0, -500.0],
        [280.0, 250.0, 0.0, 0.03, -30.0, -500.0],
        [280.0, 250.0, 0.0, 0.03, 200.0, 100.0],
        [280.0, 0.0, 0.0, -0.03, 200.0, -500.0],
        [280.0, 0.0, 0.0, -0.03, -30.0, -500.0],
        [500.0, 400.0, 60.0, -0.1, 300.0, -200.0],
        [-585.0, 556.0, 0.0, -0.229, -294.0, -5.5],
        [-80.8, 242.5, 0.0, -0.237, -487.0, -566.0],
        [-759.0, 66.3, 0.0, -0.282, -142.6, -340.0],
    ]
    .iter()
    .map(|s| {
        json!({"omega_p": s[0], "omega_t": s[1], "omega_s": s[2], "Q": s[3],
               "pump_torque": s[4], "turbine_torque": s[5]})
    })
    .collect();
    let (components, components_run) = components_run();
    json!({
        "fmus": [&fmus.plain, &fmus.paper_forward, &fmus.engine_braking, &fmus.msd, &fmus.rlc, &fmus.user_file, &fmus.components],
        "paper_forward": {
            "fmu": fmus.paper_forward, "plain": fmus.plain,
            "start_values": {"omega_p": 280.0, "omega_t": 0.0, "omega_s": 0.0, "Q": 0.13}, "inputs": rows, "input_names": names, "stop_time": stop_time,
            "unlock_time": unlock, "unlock_speed_ratio": forward.output("speed_ratio").unwrap()[at_unlock],
            "final": finals,
        },
        "engine_braking": {
            "fmu": fmus.engine_braking, "inputs": braking_rows, "input_names": braking_names,
            "t_end": 3.0, "reversals": switches(&braking, "flow"),
        },
        "grids": [
            grid_case("rotational_msd", &fmus.msd, (&msd, 0.01), rotational_msd::model().unwrap(), Some("step")),
            grid_case("rlc_network", &fmus.rlc, (&rlc, 0.0002), rlc_network::model().unwrap(), None),
            grid_case("two_disks", &fmus.components, (&components_run, 0.01), &components, None),
        ],
        "jacobians": {"fmu": fmus.paper_forward, "starts": starts, "mode_outputs": ["mode.22", "mode.flow"],
                      "modes": torque_converter::Simulator::default().modes().len()},
        "misuse": {"fmu": fmus.paper_forward},
        "structured": {"fmu": fmus.components, "names": ["first.omega", "second.twist", "der(first.omega)", "second.I"]},
        "readme": {"readme": root().join("README.md"), "fmu": fmus.paper_forward, "unlock_time": unlock},
    })
}

#[test]
fn fmpy_runs_the_exported_fmus_as_graphsim_does() {
    let python = python();
    let dir = work_dir();
    let references = references();
    let path = dir.join("references.json");
    std::fs::write(&path, serde_json::to_string(&references).unwrap()).unwrap();
    let output = std::process::Command::new(python)
        .arg(root().join("tests/fmpy/check_fmus.py"))
        .arg(&path)
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&output.stdout);
    println!("{report}");
    assert!(
        output.status.success(),
        "FMPy's checks failed:\n{report}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// An FMU's `modelDescription.xml`.
fn description(fmu: &Path) -> String {
    let file = std::fs::File::open(fmu).unwrap();
    let mut archive = zip::ZipArchive::new(file).unwrap();
    let mut text = String::new();
    std::io::Read::read_to_string(
        &mut archive.by_name("modelDescription.xml").unwrap(),
        &mut text,
    )
    .unwrap();
    text
}

#[test]
fn an_fmu_offers_the_interfaces_asked_for() {
    let both = description(&exports().paper_forward);
    assert!(both.contains("<ModelExchange ") && both.contains("<CoSimulation "));
    let me_only = description(&exports().engine_braking);
    assert!(me_only.contains("<ModelExchange ") && !me_only.contains("<CoSimulation "));
}

/// The FMU's binary loaded into this process and driven through the C API.
mod c_api {
    use super::*;
    use std::ffi::{c_char, c_void};
    use std::sync::Mutex;

    static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

    extern "C" fn logger(_: *mut c_void, status: i32, _: *const c_char, message: *const c_char) {
        let message = unsafe { std::ffi::CStr::from_ptr(message) }.to_string_lossy();
        LOG.lock().unwrap().push(format!("{status}: {message}"));
    }

    type Log = extern "C" fn(*mut c_void, i32, *const c_char, *const c_char);
    type Instantiate = unsafe extern "C" fn(
        *const c_char,
        *const c_char,
        *const c_char,
        bool,
        bool,
        *mut c_void,
        Log,
    ) -> *mut c_void;
    type Unary = unsafe extern "C" fn(*mut c_void) -> i32;
    type Vector = unsafe extern "C" fn(*mut c_void, *mut f64, usize) -> i32;
    type Floats = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f64, usize) -> i32;
    type EnterInit = unsafe extern "C" fn(*mut c_void, bool, f64, f64, bool, f64) -> i32;

    /// A variable's value reference, read from a model description.
    fn value_reference(description: &str, name: &str) -> u32 {
        let at = description
            .find(&format!("name=\"{name}\" valueReference=\""))
            .unwrap();
        description[at..]
            .split("valueReference=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    }

    /// The binary, the token and the description from an FMU.
    fn unpack(fmu: &Path) -> (PathBuf, String, String) {
        let mut archive = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
        let dir = fmu.with_extension("unpacked");
        archive.extract(&dir).unwrap();
        let description = std::fs::read_to_string(dir.join("modelDescription.xml")).unwrap();
        let token = description
            .split("instantiationToken=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .to_owned();
        (
            dir.join("binaries/x86_64-linux/torque_converter.so"),
            token,
            description,
        )
    }

    #[test]
    fn derivatives_through_the_c_api_equal_the_generated_simulator() {
        use graphsim_generated::torque_converter::Simulator;
        let (binary, token, description) = unpack(&exports().paper_forward);
        let library = unsafe { libloading::Library::new(&binary) }.unwrap();
        unsafe {
            let instantiate: libloading::Symbol<Instantiate> =
                library.get(b"fmi3InstantiateModelExchange").unwrap();
            let enter_init: libloading::Symbol<EnterInit> =
                library.get(b"fmi3EnterInitializationMode").unwrap();
            let exit_init: libloading::Symbol<Unary> =
                library.get(b"fmi3ExitInitializationMode").unwrap();
            let continuous: libloading::Symbol<Unary> =
                library.get(b"fmi3EnterContinuousTimeMode").unwrap();
            let set_states: libloading::Symbol<
                unsafe extern "C" fn(*mut c_void, *const f64, usize) -> i32,
            > = library.get(b"fmi3SetContinuousStates").unwrap();
            let derivatives: libloading::Symbol<Vector> =
                library.get(b"fmi3GetContinuousStateDerivatives").unwrap();
            let get: libloading::Symbol<Floats> = library.get(b"fmi3GetFloat64").unwrap();
            let set: libloading::Symbol<
                unsafe extern "C" fn(*mut c_void, *const u32, usize, *const f64, usize) -> i32,
            > = library.get(b"fmi3SetFloat64").unwrap();
            let enter_step: libloading::Symbol<Unary> = library.get(b"fmi3EnterStepMode").unwrap();
            let free: libloading::Symbol<unsafe extern "C" fn(*mut c_void)> =
                library.get(b"fmi3FreeInstance").unwrap();
            let token = std::ffi::CString::new(token).unwrap();
            let instance = instantiate(
                c"rust".as_ptr(),
                token.as_ptr(),
                c"".as_ptr(),
                false,
                false,
                std::ptr::null_mut(),
                logger,
            );
            assert!(!instance.is_null(), "{:?}", LOG.lock().unwrap());
            assert_eq!(enter_init(instance, false, 0.0, 0.0, false, 0.0), 0);
            assert_eq!(exit_init(instance), 0);
            assert_eq!(continuous(instance), 0);
            // The paper-forward start: mode 22=locked, flow=forward (mode 0).
            let mut simulator = Simulator::default();
            let u = [200.0, -500.0];
            let inputs = [
                value_reference(&description, "pump_torque"),
                value_reference(&description, "turbine_torque"),
            ];
            assert_eq!(set(instance, inputs.as_ptr(), 2, u.as_ptr(), 2), 0);
            for (k, q) in [
                [280.0, 0.0, 0.13],
                [300.0, 120.0, 0.09],
                [650.0, 480.0, 0.08],
            ]
            .iter()
            .enumerate()
            {
                let x = [q[0], q[1], 0.0, q[2]];
                assert_eq!(set_states(instance, x.as_ptr(), 4), 0);
                let mut rate = [0.0; 4];
                assert_eq!(derivatives(instance, rate.as_mut_ptr(), 4), 0);
                let mut expected = [0.0; 3];
                simulator.rate(0, 0.0, q, &u, &mut expected).unwrap();
                assert_eq!(
                    [rate[0], rate[1], rate[3]],
                    expected,
                    "state {k}: the FMU's rate is the generated simulator's"
                );
                assert_eq!(rate[2], 0.0, "the locked stator does not move");
            }
            // Misuse: an unknown value reference, then the wrong interface's function.
            let (vr, mut value) = (123_456u32, 0.0);
            assert_eq!(get(instance, &vr, 1, &mut value, 1), 3);
            assert_eq!(enter_step(instance), 3);
            free(instance);
            free(instance);
            assert_eq!(exit_init(instance), 3, "a freed instance is refused");
            let log = LOG.lock().unwrap();
            assert!(
                log.iter()
                    .any(|m| m.starts_with("3: fmi3GetFloat64") && m.contains("123456")),
                "{log:?}"
            );
            assert!(
                log.iter()
                    .any(|m| m.contains("fmi3EnterStepMode is a co-simulation function")),
                "{log:?}"
            );
        }
    }

    /// A hostile importer: thousands of calls in random order with random value
    /// references, lengths, values (NaN and infinities among them) and handles, on several
    /// instances. Every call returns a status of the standard, and the process lives.
    #[test]
    fn random_calls_get_statuses_not_crashes() {
        let (binary, token, _) = unpack(&exports().paper_forward);
        let library = unsafe { libloading::Library::new(&binary) }.unwrap();
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |n: u64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed % n
        };
        let values = [0.0, 1.0, -1.0, 280.0, 1e300, f64::NAN, f64::INFINITY, -0.05];
        unsafe {
            let me: libloading::Symbol<Instantiate> =
                library.get(b"fmi3InstantiateModelExchange").unwrap();
            let unary: Vec<libloading::Symbol<Unary>> = [
                &b"fmi3ExitInitializationMode"[..],
                b"fmi3EnterEventMode",
                b"fmi3EnterContinuousTimeMode",
                b"fmi3EnterStepMode",
                b"fmi3Terminate",
                b"fmi3Reset",
            ]
            .iter()
            .map(|name| library.get(*name).unwrap())
            .collect();
            let enter_init: libloading::Symbol<EnterInit> =
                library.get(b"fmi3EnterInitializationMode").unwrap();
            let get: libloading::Symbol<Floats> = library.get(b"fmi3GetFloat64").unwrap();
            let set: libloading::Symbol<
                unsafe extern "C" fn(*mut c_void, *const u32, usize, *const f64, usize) -> i32,
            > = library.get(b"fmi3SetFloat64").unwrap();
            let vector: Vec<libloading::Symbol<Vector>> = [
                &b"fmi3GetContinuousStateDerivatives"[..],
                b"fmi3GetEventIndicators",
                b"fmi3GetContinuousStates",
            ]
            .iter()
            .map(|name| library.get(*name).unwrap())
            .collect();
            let set_states: libloading::Symbol<
                unsafe extern "C" fn(*mut c_void, *const f64, usize) -> i32,
            > = library.get(b"fmi3SetContinuousStates").unwrap();
            let set_time: libloading::Symbol<unsafe extern "C" fn(*mut c_void, f64) -> i32> =
                library.get(b"fmi3SetTime").unwrap();
            let update: libloading::Symbol<
                unsafe extern "C" fn(
                    *mut c_void,
                    *mut bool,
                    *mut bool,
                    *mut bool,
                    *mut bool,
                    *mut bool,
                    *mut f64,
                ) -> i32,
            > = library.get(b"fmi3UpdateDiscreteStates").unwrap();
            let directional: libloading::Symbol<
                unsafe extern "C" fn(
                    *mut c_void,
                    *const u32,
                    usize,
                    *const u32,
                    usize,
                    *const f64,
                    usize,
                    *mut f64,
                    usize,
                ) -> i32,
            > = library.get(b"fmi3GetDirectionalDerivative").unwrap();
            let free: libloading::Symbol<unsafe extern "C" fn(*mut c_void)> =
                library.get(b"fmi3FreeInstance").unwrap();
            let token = std::ffi::CString::new(token).unwrap();
            let mut handles: Vec<*mut c_void> = Vec::new();
            let mut statuses = [0usize; 5];
            for _ in 0..20_000 {
                if handles.len() < 3 {
                    let h = me(
                        c"fuzz".as_ptr(),
                        token.as_ptr(),
                        c"".as_ptr(),
                        false,
                        false,
                        std::ptr::null_mut(),
                        logger,
                    );
                    assert!(!h.is_null());
                    handles.push(h);
                }
                // Now and then a handle that was freed or never given out.
                let handle = match next(20) {
                    0 => std::ptr::without_provenance_mut(usize::MAX - next(1000) as usize),
                    _ => handles[next(handles.len() as u64) as usize],
                };
                let n = next(6) as usize;
                let vrs: Vec<u32> = (0..n).map(|_| next(52) as u32).collect();
                let mut buffer: Vec<f64> =
                    (0..n.max(4)).map(|_| values[next(8) as usize]).collect();
                let status = match next(10) {
                    0 => unary[next(unary.len() as u64) as usize](handle),
                    1 => enter_init(
                        handle,
                        next(2) == 0,
                        1e-6,
                        values[next(8) as usize],
                        false,
                        0.0,
                    ),
                    2 => get(
                        handle,
                        vrs.as_ptr(),
                        n,
                        buffer.as_mut_ptr(),
                        next(6) as usize,
                    ),
                    3 => set(handle, vrs.as_ptr(), n, buffer.as_ptr(), next(6) as usize),
                    4 => vector[next(vector.len() as u64) as usize](
                        handle,
                        buffer.as_mut_ptr(),
                        next(5) as usize,
                    ),
                    5 => set_states(handle, buffer.as_ptr(), next(5) as usize),
                    6 => set_time(handle, values[next(8) as usize]),
                    7 => {
                        let mut flags = [false; 5];
                        let mut next_time = 0.0;
                        let [a, b, c, d, e] = &mut flags;
                        update(handle, a, b, c, d, e, &mut next_time)
                    }
                    8 => {
                        let knowns: Vec<u32> = (0..n).map(|_| next(52) as u32).collect();
                        let mut out = vec![0.0; n];
                        directional(
                            handle,
                            vrs.as_ptr(),
                            n,
                            knowns.as_ptr(),
                            n,
                            buffer.as_ptr(),
                            n,
                            out.as_mut_ptr(),
                            n,
                        )
                    }
                    _ => {
                        let k = next(handles.len() as u64) as usize;
                        free(handles.swap_remove(k));
                        0
                    }
                };
                assert!((0..=4).contains(&status), "status {status}");
                statuses[status as usize] += 1;
            }
            for h in handles {
                free(h);
            }
            assert!(statuses[0] > 1000 && statuses[3] > 1000, "{statuses:?}");
        }
    }
}

/// The overrides a run takes are an FMU's start values: the parameter's, the state's and
/// the default experiment's stop time, as `graphsim fmu --param/--initial/--t-end` wrote
/// them; the unchanged export keeps the model's own.
#[test]
fn the_overrides_are_the_fmus_start_values() {
    let start = |text: &str, name: &str| -> f64 {
        let at = text
            .find(&format!("name=\"{name}\""))
            .unwrap_or_else(|| panic!("no variable {name}"));
        let element = &text[text[..at].rfind('<').unwrap()..];
        let element = &element[..element.find('>').unwrap()];
        let value = element.split("start=\"").nth(1).expect("a start value");
        value[..value.find('"').unwrap()].parse().unwrap()
    };
    let stop = |text: &str| -> f64 {
        let value = text
            .split("stopTime=\"")
            .nth(1)
            .expect("a default experiment");
        value[..value.find('"').unwrap()].parse().unwrap()
    };
    let exports = exports();
    let (nominal, started) = (description(&exports.msd), description(&exports.msd_started));
    // models/rotational_msd.toml: k = 20, omega starts at 0, the step scenario ends at 10 s.
    assert_eq!(
        (
            start(&nominal, "k"),
            start(&nominal, "omega"),
            stop(&nominal)
        ),
        (20.0, 0.0, 10.0)
    );
    assert_eq!(
        (
            start(&started, "k"),
            start(&started, "omega"),
            stop(&started)
        ),
        (25.0, 0.5, 4.0)
    );
}
