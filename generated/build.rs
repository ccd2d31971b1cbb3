//! Generates the simulators of the models in `models/` into OUT_DIR at build time.

fn main() {
    // Symbolica's banner would land among cargo's build-script directives.
    if std::env::var_os("SYMBOLICA_HIDE_BANNER").is_none() {
        // SAFETY: first thing in a single-threaded build script.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
        }
    }
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    graphsim_codegen::Builder::new()
        .model(models.join("torque_converter.toml"))
        .model(models.join("rotational_msd.toml"))
        .model(models.join("rlc_network.toml"))
        .model(models.join("driveline.toml"))
        .generate()
        .unwrap_or_else(|e| panic!("generating the built-in simulators failed:\n{e}"));
}
