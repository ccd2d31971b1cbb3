//! Generates the DC motor's simulator into OUT_DIR, as a user's own crate would.

fn main() {
    graphsim_codegen::Builder::new()
        .model("dc_motor.toml")
        .generate()
        .unwrap_or_else(|e| panic!("{e}"));
}
