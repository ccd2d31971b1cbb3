//! Generates the crate's simulators into OUT_DIR, as a user's own crate would: the DC
//! motor and the winch (which includes the motor) from their model files, a circuit
//! whose every name is a Rust keyword, two disks instanced from one component file and
//! the same system written flat, and two
//! models built in Rust and handed to the builder as they are, large enough for the
//! generated code's large-model form (a sparse mass-matrix solve, functions split into
//! parts): a 300-stage RC ladder, and a chain of 10 bodies (20 states) whose first mass
//! grows with its speed, so that its mass matrix is refactored at every call instead of
//! once.

/// Stages of the generated ladder.
const LADDER_STAGES: usize = 300;

fn main() {
    let ladder = graphsim_core::families::rc_ladder(LADDER_STAGES);
    let mut chain =
        graphsim_core::families::family("msd-chain", 10).unwrap_or_else(|e| panic!("{e}"));
    chain.name = "varying_mass_chain".to_owned();
    if let Some(first) = chain.edges.iter_mut().find(|e| e.id == "m1") {
        first.value = Some("m*(1 + 0.5*v_m1^2)".to_owned());
    }
    graphsim_codegen::Builder::new()
        .model("dc_motor.toml")
        .model("winch.toml")
        .model("keywords.toml")
        .model("../../models/components/two_disks.toml")
        .model("../../models/components/two_disks_flat.toml")
        .model_value(ladder)
        .model_value(chain)
        .generate()
        .unwrap_or_else(|e| panic!("{e}"));
}
