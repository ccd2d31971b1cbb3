//! Generates the crate's simulators into OUT_DIR, as a user's own crate would: the DC
//! motor from its model file, and a 300-stage RC ladder built in Rust and written out
//! as a model file first (large enough for the generated code's large-model form:
//! a sparse mass-matrix solve and functions split into parts).

use std::path::PathBuf;

/// Stages of the generated ladder.
const LADDER_STAGES: usize = 300;

fn main() {
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let ladder_model = graphsim_core::families::rc_ladder(LADDER_STAGES);
    let ladder = out_dir.join(format!("{}.toml", ladder_model.name));
    let text = graphsim_core::write_model(&ladder_model);
    // Rewritten only when it changes, so that cargo does not rebuild for nothing.
    if std::fs::read_to_string(&ladder).ok().as_deref() != Some(text.as_str()) {
        std::fs::write(&ladder, text).unwrap_or_else(|e| panic!("{}: {e}", ladder.display()));
    }
    graphsim_codegen::Builder::new()
        .model("dc_motor.toml")
        .model(&ladder)
        .generate()
        .unwrap_or_else(|e| panic!("{e}"));
}
