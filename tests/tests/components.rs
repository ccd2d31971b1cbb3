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
fn assert_same_run<A: AsRef<str>, B: AsRef<str>>(
    instanced: &Run,
    flat: &Run,
    names: &[(A, B)],
    tolerance: f64,
) {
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
        let (x, y) = (
            instanced.output(a.as_ref()).unwrap(),
            flat.output(b.as_ref()).unwrap(),
        );
        let worst = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let scale = y.iter().map(|q| q.abs()).fold(1e-300, f64::max);
        assert!(
            worst <= tolerance * scale,
            "{} against {}: {worst:e}",
            a.as_ref(),
            b.as_ref()
        );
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

/// `stage[3].u_C` as the family names it, `u_C3`: the instance's index after its name.
fn flat_name(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find('[') {
        let start = rest[..open]
            .rfind(|c: char| !(c.is_alphanumeric() || c == '_'))
            .map_or(0, |k| k + 1);
        let close = open + rest[open..].find("].").expect("an instance's name");
        let index = &rest[open + 1..close];
        let after = &rest[close + 2..];
        let end = after
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(after.len());
        out.push_str(&rest[..start]);
        out.push_str(&after[..end]);
        out.push_str(index);
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

/// Both models derive to one mode each with the same states (the array's named as the
/// family names them), and each state's equation, row of the mass matrix included, is
/// the same function of the same names, decided by symbolica, not by text.
fn assert_same_equations(array: &graphsim_core::Model, family: &graphsim_core::Model) {
    let derive = |model: &graphsim_core::Model| {
        let report = graphsim_core::check(model);
        assert!(report.is_ok(), "{:#?}", report.diagnostics);
        graphsim_symbolic::derive(report.graph.as_ref().unwrap()).unwrap()
    };
    let (a, f) = (derive(array), derive(family));
    let (a, f) = (&a.modes[0], &f.modes[0]);
    let names = |m: &graphsim_core::equations::ModeEquations, rename: bool| -> Vec<String> {
        (m.states.iter())
            .map(|s| {
                if rename {
                    flat_name(&s.name)
                } else {
                    s.name.clone()
                }
            })
            .collect()
    };
    let (a_names, f_names) = (names(a, true), names(f, false));
    let mut sorted = (a_names.clone(), f_names.clone());
    sorted.0.sort();
    sorted.1.sort();
    assert_eq!(sorted.0, sorted.1, "the same states");
    let row_of = |name: &String| f_names.iter().position(|n| n == name).unwrap();
    let same = |x: Option<&str>, y: Option<&str>| match (x, y) {
        (None, None) => true,
        (Some(x), Some(y)) => graphsim_symbolic::identical(&flat_name(x), y).unwrap(),
        (Some(x), None) | (None, Some(x)) => {
            graphsim_symbolic::identical(&flat_name(x), "0").unwrap()
        }
    };
    for (i, name) in a_names.iter().enumerate() {
        let r = row_of(name);
        assert!(
            same(Some(&a.rhs[i]), Some(&f.rhs[r])),
            "{name}: {} against {}",
            a.rhs[i],
            f.rhs[r]
        );
        for (j, column) in a_names.iter().enumerate() {
            let c = row_of(column);
            assert!(
                same(a.mass_matrix.get(i, j), f.mass_matrix.get(r, c)),
                "M[{name}, {column}]"
            );
        }
    }
}

#[test]
fn the_arrays_derive_the_family_files_equations() {
    use graphsim_core::families;
    assert_same_equations(
        &read(&components("rc_ladder.toml")),
        &families::rc_ladder(3),
    );
    assert_same_equations(
        &read(&components("stiff_rc_ladder.toml")),
        &families::stiff_rc_ladder(12),
    );
    assert_same_equations(
        &read(&components("msd_chain.toml")),
        &families::family("msd-chain", 3).unwrap(),
    );
}

/// A ladder array's file and its family's model of `stages` stages run alike: every
/// capacitor's voltage, `stage[k].u_C` against `u_C{k}`.
fn assert_ladder_runs_as_family(file: &str, family: graphsim_core::Model, stages: usize) {
    let array = run(read(&components(file)), "step");
    let family = run(family, "step");
    let pairs: Vec<(String, String)> = (1..=stages)
        .map(|k| (format!("stage[{k}].u_C"), format!("u_C{k}")))
        .collect();
    assert_same_run(&array, &family, &pairs, 1e-12);
}

#[test]
fn the_stiff_array_runs_as_the_family_file() {
    let family = graphsim_core::families::stiff_rc_ladder(12);
    assert_ladder_runs_as_family("stiff_rc_ladder.toml", family, 12);
}

#[test]
fn an_array_of_stages_runs_as_the_family_file() {
    assert_ladder_runs_as_family("rc_ladder.toml", graphsim_core::families::rc_ladder(3), 3);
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
    // The load's edge comes before the bodies' in the array's file and after them in the
    // family's: the same equations, their terms summed in another order, so the runs
    // agree to rounding rather than bit for bit.
    assert_same_run(&array, &family, &pairs, 1e-9);
}
