//! What the criterion benchmarks share: this run's medians, read back from criterion's
//! estimates so that each bench can print ratios and growth exponents.

use std::path::PathBuf;

/// The places criterion may have written to, by its own precedence: CRITERION_HOME,
/// CARGO_TARGET_DIR, the workspace's target directory (from `cargo metadata`), and
/// `target/criterion` below the working directory when that query fails (offline).
fn candidates() -> Vec<PathBuf> {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return vec![PathBuf::from(home)];
    }
    if let Some(target) = std::env::var_os("CARGO_TARGET_DIR") {
        return vec![PathBuf::from(target).join("criterion")];
    }
    vec![
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/criterion"),
        PathBuf::from("target/criterion"),
    ]
}

/// The median of benchmark `id` in `group` from this run, in nanoseconds: of the places
/// criterion may have written to, the one it wrote to last. (Run from a directory
/// outside the workspace, criterion writes below that directory, and the workspace's
/// own estimates are an earlier run's.)
pub fn median(group: &str, id: &str) -> Option<f64> {
    let newest = candidates()
        .into_iter()
        .map(|home| home.join(group).join(id).join("new/estimates.json"))
        .filter_map(|path| Some((std::fs::metadata(&path).ok()?.modified().ok()?, path)))
        .max_by_key(|(written, _)| *written)?;
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(newest.1).ok()?).ok()?;
    json["median"]["point_estimate"].as_f64()
}
