//! The embedding API: a scenario in one call, generated and interpreted, with overrides.

use crate::common;

use common::model;
use graphsim_core::sim::{Overrides, RunError};
use graphsim_generated::torque_converter;

/// `run` on the generated module and on the interpreted path give the same run: the
/// same switches at the same times and the same final outputs. The tapes do the same
/// arithmetic but the mass solves round differently, and over 390 steps and two
/// switches (the first a slowly crossing guard) that grows to about 2e-9: hence 1e-8,
/// three orders below the scenario's rtol and far below what any difference in the
/// equations would give.
#[test]
fn generated_and_interpreted_runs_agree_in_one_call() {
    let generated = torque_converter::run("paper-forward").expect("runs");
    let mut interpreted =
        graphsim_symbolic::interpreted(&model("torque_converter")).expect("derives");
    let other = interpreted.run("paper-forward").expect("runs");
    assert_eq!(generated.events().len(), other.events().len());
    for (a, b) in generated.events().iter().zip(other.events()) {
        assert_eq!((&a.element, &a.from, &a.to), (&b.element, &b.from, &b.to));
        assert!(
            (a.t - b.t).abs() <= 1e-8 * a.t.max(1.0),
            "{} vs {}",
            a.t,
            b.t
        );
    }
    for name in generated.output_names() {
        let (a, b) = (
            generated.final_value(name).unwrap(),
            other.final_value(name).unwrap(),
        );
        assert!(
            (a - b).abs() <= 1e-8 * a.abs().max(1.0),
            "{name}: {a} vs {b}"
        );
    }
    // The stator unlocks once, then the run stops on its speed.
    let unlock = &generated.events()[0];
    assert_eq!(unlock.element.as_deref(), Some("22"));
    assert!(unlock.from.contains("22=locked") && unlock.to.contains("22=free"));
    assert_eq!(generated.events().last().unwrap().element, None);
    let omega_s = generated.final_value("omega_s").unwrap();
    // Located on the step's interpolant, the stop holds to the run's rtol (1e-5).
    assert!(
        (omega_s - 80.0).abs() <= 1e-5 * 80.0,
        "stops at omega_s = 80: {omega_s}"
    );
}

/// An input given as a function in place of the scenario's ramp reproduces the run to
/// the solver's tolerance (the ramp's corner at t = 5 s is a breakpoint the run steps
/// onto; a function's corners are not known to it), a table of the ramp's corners
/// reproduces it exactly, and an output grid gives evenly spaced samples.
#[test]
fn an_input_function_equal_to_the_ramp_gives_the_same_run() {
    let plain = torque_converter::run_with("paper-forward", &Overrides::new().output_step(0.5))
        .expect("runs");
    let ramp = |t: f64| {
        if t <= 0.0 {
            200.0
        } else if t >= 5.0 {
            510.0
        } else {
            200.0 + (510.0 - 200.0) * t / 5.0
        }
    };
    let replaced = torque_converter::run_with(
        "paper-forward",
        &Overrides::new()
            .output_step(0.5)
            .input_fn("pump_torque", ramp),
    )
    .expect("runs");
    assert_eq!(plain.time(), replaced.time());
    let (a, b) = (
        plain.output("omega_p").unwrap_or(&[]),
        replaced.output("omega_p").unwrap_or(&[]),
    );
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= 1e-4 * x.abs(), "omega_p {x} against {y}");
    }
    let corners = graphsim_core::InputTable::new(
        vec![0.0, 5.0],
        vec![200.0, 510.0],
        graphsim_core::Interpolation::Linear,
        true,
    );
    let tabled = torque_converter::run_with(
        "paper-forward",
        &Overrides::new().output_step(0.5).input(
            "pump_torque",
            graphsim_core::sim::InputOverride::Table(std::sync::Arc::new(corners)),
        ),
    )
    .expect("runs");
    assert_eq!(plain.time(), tabled.time());
    assert_eq!(plain.output("omega_p"), tabled.output("omega_p"));
    let t = plain.time();
    assert!(
        t.windows(2)
            .take(30)
            .all(|w| (w[1] - w[0] - 0.5).abs() < 1e-12)
    );
}

/// Wrong names are errors that say what the names can be.
#[test]
fn wrong_names_list_the_valid_ones() {
    let unknown = torque_converter::run("paper-backwards").unwrap_err();
    assert!(matches!(unknown, RunError::Plan(_)), "{unknown:?}");
    assert!(unknown.to_string().contains("paper-forward"), "{unknown}");
    for overrides in [
        Overrides::new().parameter("Rq", 0.1),
        Overrides::new().input("pump", graphsim_core::sim::InputOverride::Constant(1.0)),
        Overrides::new().initial("omega_x", 1.0),
    ] {
        let e = torque_converter::run_with("paper-forward", &overrides).unwrap_err();
        assert!(matches!(e, RunError::UnknownName { .. }), "{e:?}");
    }
    let e = torque_converter::run_with("paper-forward", &Overrides::new().tolerances(0.0, 1e-9))
        .unwrap_err();
    assert!(e.to_string().contains("rtol"), "{e}");
}
