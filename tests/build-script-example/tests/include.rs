//! The winch includes the DC motor's model file: the generated module runs its scenario
//! in one call and reaches the steady speed the equations give, and the build script
//! told cargo to rerun when the included file changes, not only the winch's own.

use graphsim_build_script_example::winch;

/// At steady state V = R i + K ω_m, K i = b ω_m + τ_gear and τ_gear = (b_d ω_d + T)/n
/// with ω_d = ω_m/n (the gear passes power at ratio n), so
/// ω_m = (K V/R − T/n) / (K²/R + b + b_d/n²).
#[test]
fn the_winch_lifts_at_the_steady_speed_in_one_call() {
    let run = winch::run("lift").expect("the scenario runs");
    let p = winch::Params::default();
    let v = 12.0;
    let expected = (p.K * v / p.R - p.T_load / p.n) / (p.K * p.K / p.R + p.b + p.bd / (p.n * p.n));
    let omega = run.final_value("omega").expect("an output");
    let drum = run.final_value("omega_drum").expect("an output");
    assert!(
        (omega - expected).abs() <= 1e-6 * expected,
        "motor at {omega}, expected {expected}"
    );
    assert!((drum - omega / p.n).abs() <= 1e-9 * drum.abs());
    assert_eq!(
        run.time().len(),
        run.output("omega").expect("an output").len()
    );
    assert!(run.events().is_empty(), "a winch has no modes");
}

/// Overrides change one run only: a heavier load lifts slower by exactly the change in
/// the numerator above, and the next plain run is as before.
#[test]
fn overrides_change_one_run_only() {
    use graphsim_core::sim::Overrides;
    let mut simulation = winch::simulation().expect("the embedded model reads");
    let p = winch::Params::default();
    let heavy = simulation
        .run_with(
            "lift",
            &Overrides::new().parameter("T_load", 2.0 * p.T_load),
        )
        .expect("runs");
    let plain = simulation.run("lift").expect("runs");
    let denominator = p.K * p.K / p.R + p.b + p.bd / (p.n * p.n);
    let drop = p.T_load / p.n / denominator;
    let (slow, fast) = (
        heavy.final_value("omega").unwrap(),
        plain.final_value("omega").unwrap(),
    );
    assert!(
        ((fast - slow) - drop).abs() <= 1e-6 * drop,
        "{fast} - {slow} vs {drop}"
    );
    let unknown = simulation.run_with("lift", &Overrides::new().parameter("T_lod", 1.0));
    assert!(
        unknown
            .as_ref()
            .is_err_and(|e| e.to_string().contains("T_load")),
        "{unknown:?}"
    );
}

/// What the build script printed, as cargo keeps it beside OUT_DIR: a rerun line for
/// the winch's file and one for the file it includes. (The build script generates the
/// motor on its own too, so the next test checks what `Builder` records for the winch
/// alone.)
#[test]
fn the_build_script_watches_the_included_file() {
    let out_dir = std::path::Path::new(env!("OUT_DIR"));
    let output = std::fs::read_to_string(out_dir.with_file_name("output"))
        .expect("cargo keeps the build script's output beside OUT_DIR");
    let watched: Vec<&str> = output
        .lines()
        .filter_map(|l| l.strip_prefix("cargo:rerun-if-changed="))
        .collect();
    for file in ["winch.toml", "dc_motor.toml"] {
        assert!(
            watched.iter().any(|w| w.ends_with(file)),
            "no rerun line for {file} in {watched:?}"
        );
    }
}

/// The winch alone: the files `Builder` read for it are its own and its include's,
/// and its directives name both.
#[test]
fn the_builder_records_every_file_a_model_was_read_from() {
    let dir = std::env::temp_dir().join(format!("graphsim-include-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let generated = graphsim_codegen::Builder::new()
        .model(root.join("winch.toml"))
        .out_dir(&dir)
        .generate_without_directives()
        .expect("generates");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        generated.read,
        vec![root.join("winch.toml"), root.join("dc_motor.toml")]
    );
    let directives = generated.cargo_directives();
    assert_eq!(directives.lines().count(), 2, "{directives}");
    assert!(directives.contains("dc_motor.toml"), "{directives}");
}
