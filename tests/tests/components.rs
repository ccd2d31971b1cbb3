//! Components: a model built from instances of one component file runs as the same
//! system written flat by hand, and an array of stages as `graphsim family`'s file.

use graphsim_core::sim::Run;
use std::path::{Path, PathBuf};

fn components(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models/components")
        .join(file)
}

/// The run of `scenario` of a model read from `path` (or given), on the interpreted path.
fn run(model: graphsim_core::Model, scenario: &str) -> Run {
    graphsim_symbolic::interpreted(&model)
        .unwrap_or_else(|e| panic!("{e}"))
        .run(scenario)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn read(path: &Path) -> graphsim_core::Model {
    let loaded = graphsim_core::read_model_file(path);
    assert!(
        !loaded.diagnostics.iter().any(|d| d.is_error()),
        "{:#?}",
        loaded.diagnostics
    );
    loaded.model.expect("reads")
}

/// The two runs take the same steps, and each `(instanced, flat)` pair of outputs agrees
/// at every one, times and values to `tolerance` of their largest.
fn assert_same_run(instanced: &Run, flat: &Run, names: &[(&str, &str)], tolerance: f64) {
    let (t, u) = (instanced.time(), flat.time());
    assert_eq!(t.len(), u.len(), "the same number of steps");
    let end = u.last().copied().unwrap_or(1.0);
    let worst_t = t
        .iter()
        .zip(u)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst_t <= tolerance * end,
        "the steps' times differ by {worst_t:e}"
    );
    for (a, b) in names {
        let (x, y) = (instanced.output(a).unwrap(), flat.output(b).unwrap());
        let worst = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let scale = y.iter().map(|q| q.abs()).fold(1e-300, f64::max);
        assert!(worst <= tolerance * scale, "{a} against {b}: {worst:e}");
    }
}

#[test]
fn two_instances_run_as_the_system_written_flat() {
    let instanced = run(read(&components("two_disks.toml")), "spin-up");
    let flat = run(read(&components("two_disks_flat.toml")), "spin-up");
    let pairs = [
        ("first.omega", "omega1"),
        ("first.twist", "twist1"),
        ("second.omega", "omega2"),
        ("second.twist", "twist2"),
        ("spread", "spread"),
    ];
    assert_same_run(&instanced, &flat, &pairs, 1e-12);
    // The instances' own parameters: the second disk is the heavier, and its shaft the
    // parent's stiffness.
    let model = read(&components("two_disks.toml"));
    let value = |name: &str| {
        model
            .parameters
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.value)
    };
    assert_eq!(value("first.I"), Some(0.4));
    assert_eq!(value("second.I"), Some(0.9));
    assert_eq!(
        value("second.k"),
        None,
        "bound to k_shaft, no parameter of its own"
    );
    assert_eq!(value("first.k"), Some(20.0), "the component's default");
}

#[test]
fn an_array_of_stages_runs_as_the_family_file() {
    let array = run(read(&components("rc_ladder.toml")), "step");
    let family = run(graphsim_core::families::rc_ladder(3), "step");
    let pairs: Vec<(String, String)> = (1..=3)
        .map(|k| (format!("stage[{k}].u_C"), format!("u_C{k}")))
        .collect();
    let pairs: Vec<(&str, &str)> = pairs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    assert_same_run(&array, &family, &pairs, 1e-12);
}

#[test]
fn an_array_of_bodies_runs_as_the_family_chain() {
    let array = run(read(&components("msd_chain.toml")), "step");
    let family = run(
        graphsim_core::families::family("msd-chain", 3).unwrap(),
        "step",
    );
    let pairs: Vec<(String, String)> = (1..=3)
        .flat_map(|k| {
            [
                (format!("body[{k}].v_m"), format!("v_m{k}")),
                (format!("body[{k}].F_k"), format!("F_k{k}")),
            ]
        })
        .collect();
    let pairs: Vec<(&str, &str)> = pairs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    // The load's edge comes before the bodies' in the array's file and after them in the
    // family's: the same equations, their terms summed in another order, so the runs
    // agree to rounding rather than bit for bit.
    assert_same_run(&array, &family, &pairs, 1e-9);
}
