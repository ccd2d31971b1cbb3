//! The HTML reports in a real browser: Debian's chromium, headless, driven through its
//! chromedriver by the pytest suite in `tests/browser` (selenium, from the `.venv` that
//! `.ci/run` makes; chromium and chromium-driver from apt). Screenshots are kept in
//! `target/browser-tests/screenshots`.

mod common;

use common::root;
use std::path::Path;
use std::process::Command;

#[test]
fn reports_open_and_work_in_chromium() {
    let python = common::python_with("selenium", "tests/browser/requirements.txt");
    for program in ["/usr/bin/chromium", "/usr/bin/chromedriver"] {
        assert!(
            Path::new(program).exists(),
            "{program} is missing: `apt-get install chromium chromium-driver` (.ci/run does)"
        );
    }
    // chromedriver listens on the loopback interface, which is down inside `unshare -n`;
    // outside a namespace of our own this fails harmlessly (it is up already).
    let _ = Command::new("ip")
        .args(["link", "set", "lo", "up"])
        .status();
    let tested = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root().join("tests/browser"))
        .current_dir(root())
        .env("GRAPHSIM_BIN", env!("CARGO_BIN_EXE_graphsim"))
        .env("GRAPHSIM_BROWSER_OUT", root().join("target/browser-tests"))
        .status()
        .expect("pytest runs");
    assert!(
        tested.success(),
        "the browser checks failed (pytest's report is above)"
    );
}
