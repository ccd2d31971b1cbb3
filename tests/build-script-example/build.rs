//! Generates the crate's simulators into OUT_DIR, as a user's own crate would: the DC
//! motor from its model file, and two models built in Rust and written out as model
//! files first, large enough for the generated code's large-model form (a sparse
//! mass-matrix solve, functions split into parts): a 300-stage RC ladder, and a chain
//! of 10 bodies (20 states) whose first mass grows with its speed, so that its mass
//! matrix is refactored at every call instead of once.

use std::path::PathBuf;

/// Stages of the generated ladder.
const LADDER_STAGES: usize = 300;

fn main() {
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let ladder = write(&out_dir, &graphsim_core::families::rc_ladder(LADDER_STAGES));
    let mut chain = graphsim_core::families::family("msd-chain", 10).expect("a family");
    chain.name = "varying_mass_chain".to_owned();
    let first = chain
        .edges
        .iter_mut()
        .find(|e| e.id == "m1")
        .expect("the first body");
    first.value = Some("m*(1 + 0.5*v_m1^2)".to_owned());
    let chain = write(&out_dir, &chain);
    graphsim_codegen::Builder::new()
        .model("dc_motor.toml")
        .model(&ladder)
        .model(&chain)
        .generate()
        .unwrap_or_else(|e| panic!("{e}"));
}

/// Writes a model file into OUT_DIR, only when it changes (so that cargo does not
/// rebuild for nothing).
fn write(out_dir: &std::path::Path, model: &graphsim_core::Model) -> PathBuf {
    let path = out_dir.join(format!("{}.toml", model.name));
    let text = graphsim_core::write_model(model);
    if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
        std::fs::write(&path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
    path
}
