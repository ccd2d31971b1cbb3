//! Outputs that cannot do harm: no output replaces an input, a device, a pipe or a
//! symlink; directories and files are where the flags say, checked before the run; a
//! sweep's trajectories are never mixed with an earlier sweep's; includes are bounded;
//! a closed or full standard output ends the program with its own code.

mod common;

use common::{graphsim, root};
use std::os::unix::fs::FileTypeExt as _;
use std::path::Path;
use std::process::{Output, Stdio};

fn run_in(dir: &Path, args: &[&str]) -> Output {
    graphsim()
        .current_dir(dir)
        .args(args)
        .output()
        .expect("graphsim runs")
}

/// The Fig. 2 model's step response written to `out`.
fn step_response_to(dir: &Path, out: &str) -> Output {
    run_in(
        dir,
        &[
            "simulate",
            "rotational_msd",
            "--scenario",
            "step",
            "--out",
            out,
        ],
    )
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Exit code `code`, `wanted` in the message, no panic.
fn assert_refused(out: &Output, code: i32, wanted: &str) {
    let text = stderr(out);
    assert_eq!(out.status.code(), Some(code), "{text}");
    assert!(text.contains(wanted), "`{wanted}` missing from:\n{text}");
    assert!(!text.contains("panicked"), "{text}");
}

fn copy_model(dir: &Path, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(root().join(from)).unwrap();
    std::fs::write(dir.join(to), &text).unwrap();
    text
}

#[test]
fn no_output_replaces_a_file_the_model_was_read_from() {
    let dir = common::scratch("inputs");
    let model = copy_model(&dir, "models/rotational_msd.toml", "m.toml");
    let motor = copy_model(
        &dir,
        "tests/build-script-example/dc_motor.toml",
        "dc_motor.toml",
    );
    copy_model(&dir, "tests/build-script-example/winch.toml", "winch.toml");
    std::os::unix::fs::symlink("m.toml", dir.join("link.toml")).unwrap();
    std::fs::hard_link(dir.join("m.toml"), dir.join("hard.toml")).unwrap();
    // A model of a component of components: every file of the hierarchy is one it was
    // read from.
    let stage = copy_model(&dir, "models/components/disk_stage.toml", "disk_stage.toml");
    copy_model(&dir, "models/components/two_disks.toml", "two_disks.toml");
    std::fs::write(
        dir.join("rig.toml"),
        "[model]\nname = \"rig\"\n\n[[component]]\nname = \"rig\"\nfile = \"two_disks.toml\"\n\n\
         [scenarios.run]\ninputs = { \"rig.T\" = 1, \"rig.second.tau\" = 0 }\nstop = { t_end = 1 }\n",
    )
    .unwrap();
    let shipped = root().join("models/torque_converter.toml");
    let shipped_text = std::fs::read_to_string(&shipped).unwrap();
    let shipped_arg = shipped.display().to_string();
    let cases: [&[&str]; 9] = [
        &[
            "simulate",
            "rig.toml",
            "--scenario",
            "run",
            "--out",
            "two_disks.toml",
        ],
        &[
            "simulate",
            "rig.toml",
            "--scenario",
            "run",
            "--out",
            "disk_stage.toml",
        ],
        &[
            "simulate",
            "m.toml",
            "--scenario",
            "step",
            "--out",
            "m.toml",
        ],
        &[
            "simulate",
            "m.toml",
            "--scenario",
            "step",
            "--out",
            "./link.toml",
        ],
        &[
            "simulate",
            "m.toml",
            "--scenario",
            "step",
            "--out",
            "hard.toml",
        ],
        &["generate", "m.toml", "--out", "m.toml"],
        &[
            "simulate",
            "winch.toml",
            "--scenario",
            "lift",
            "--out",
            "dc_motor.toml",
        ],
        &["characteristic", "torque_converter", "--out", &shipped_arg],
        &[
            "sensitivity",
            "m.toml",
            "--scenario",
            "step",
            "--params",
            "k",
            "--out",
            "m.toml",
        ],
    ];
    for args in cases {
        let out = run_in(&dir, args);
        assert_refused(
            &out,
            2,
            "which the model was read from: the output would overwrite it",
        );
        assert!(out.stdout.is_empty(), "{args:?}: refused before the run");
    }
    assert_eq!(std::fs::read_to_string(dir.join("m.toml")).unwrap(), model);
    assert_eq!(
        std::fs::read_to_string(dir.join("disk_stage.toml")).unwrap(),
        stage
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("dc_motor.toml")).unwrap(),
        motor
    );
    assert_eq!(std::fs::read_to_string(&shipped).unwrap(), shipped_text);
    assert!(
        std::fs::symlink_metadata(dir.join("link.toml"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
}

/// A character device (a copy of /dev/null, made as root) and a named pipe are written
/// through and stay what they are.
#[test]
fn devices_and_pipes_are_written_through_not_replaced() {
    let dir = common::scratch("devices");
    let node = dir.join("null");
    let made = std::process::Command::new("mknod")
        .arg(&node)
        .args(["c", "1", "3"])
        .status()
        .is_ok_and(|s| s.success());
    let device = if made {
        node
    } else {
        Path::new("/dev/null").to_owned()
    };
    let device_arg = device.display().to_string();
    let out = step_response_to(&dir, &device_arg);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        std::fs::metadata(&device)
            .unwrap()
            .file_type()
            .is_char_device()
    );

    let fifo = dir.join("fifo");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let out = step_response_to(&dir, "fifo");
    assert!(out.status.success(), "{}", stderr(&out));
    let text = reader.join().unwrap();
    assert!(
        text.starts_with("t,omega,"),
        "the CSV came through the pipe: {}",
        &text[..text.len().min(80)]
    );
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
}

#[test]
fn a_symlink_is_followed_to_its_file_or_refused_when_it_dangles() {
    let dir = common::scratch("symlinks");
    std::fs::write(dir.join("earlier.csv"), "EARLIER\n").unwrap();
    std::os::unix::fs::symlink("earlier.csv", dir.join("link.csv")).unwrap();
    let out = step_response_to(&dir, "link.csv");
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        std::fs::symlink_metadata(dir.join("link.csv"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(dir.join("earlier.csv"))
            .unwrap()
            .starts_with("t,omega,")
    );

    std::os::unix::fs::symlink("nowhere/x.csv", dir.join("dangling.csv")).unwrap();
    let out = step_response_to(&dir, "dangling.csv");
    assert_refused(&out, 2, "is a symlink to nothing");
    assert!(!dir.join("nowhere").exists());
}

/// Wrong kinds of paths are refused before the run, and nothing is created.
#[test]
fn outputs_in_the_wrong_place_are_refused_before_the_run() {
    let dir = common::scratch("places");
    std::fs::create_dir(dir.join("a_directory")).unwrap();
    std::fs::write(dir.join("a_file"), "MINE\n").unwrap();
    let simulate = |flag: &str, path: &str| {
        run_in(
            &dir,
            &[
                "simulate",
                "torque_converter",
                "--scenario",
                "paper-forward",
                flag,
                path,
            ],
        )
    };
    let out = simulate("--out", "a_directory");
    assert_refused(
        &out,
        2,
        "--out a_directory is a directory; give a file's path",
    );
    assert!(out.stdout.is_empty());
    let out = simulate("--plot", "a_file");
    assert_refused(&out, 2, "--plot a_file is a file, not a directory");
    assert_eq!(
        std::fs::read_to_string(dir.join("a_file")).unwrap(),
        "MINE\n"
    );
    let out = simulate("--out", "/proc/self/no/such/x.csv");
    assert_refused(&out, 4, "--out /proc/self/no/such/x.csv");
    assert!(out.stdout.is_empty());
    let out = run_in(
        &dir,
        &[
            "sweep",
            "torque_converter",
            "--scenario",
            "paper-forward",
            "--param",
            "Rp=0.11:0.12:2",
            "--trajectories",
            "a_file",
        ],
    );
    assert_refused(&out, 2, "--trajectories a_file is a file, not a directory");
    let entries = std::fs::read_dir(&*dir).unwrap().count();
    assert_eq!(entries, 2, "nothing was created");
}

/// A model whose name is a path is refused, so `--plot` never writes a figure outside
/// its directory.
#[test]
fn a_model_named_like_a_path_writes_no_figure() {
    let dir = common::scratch("names");
    let text = std::fs::read_to_string(root().join("models/rotational_msd.toml")).unwrap();
    std::fs::create_dir_all(dir.join("a/b/plots")).unwrap();
    std::fs::write(
        dir.join("a/b/m.toml"),
        text.replacen("name = \"rotational_msd\"", "name = \"../../x\"", 1),
    )
    .unwrap();
    let out = run_in(
        &dir.join("a/b"),
        &[
            "simulate",
            "m.toml",
            "--scenario",
            "step",
            "--plot",
            "plots",
        ],
    );
    assert_refused(&out, 2, "the model's name `../../x` can only have");
    let svgs = walk(&dir)
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .count();
    assert_eq!(svgs, 0);
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            found.extend(walk(&path));
        } else {
            found.push(path);
        }
    }
    found
}

#[test]
fn a_sweeps_trajectories_are_never_mixed_with_an_earlier_sweeps() {
    let dir = common::scratch("trajectories");
    let sweep = |runs: &str, into: &str| {
        run_in(
            &dir,
            &[
                "sweep",
                "torque_converter",
                "--scenario",
                "paper-forward",
                "--param",
                &format!("Rp=0.11:0.12:{runs}"),
                "--trajectories",
                into,
                "--out",
                "summary.csv",
            ],
        )
    };
    assert!(sweep("3", "runs").status.success());
    let out = sweep("2", "runs");
    assert!(out.status.success(), "{}", stderr(&out));
    let mut names: Vec<String> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, [".graphsim-sweep", "run_00001.csv", "run_00002.csv"]);

    std::fs::create_dir(dir.join("mine")).unwrap();
    std::fs::write(dir.join("mine/notes.txt"), "MINE\n").unwrap();
    let out = sweep("2", "mine");
    assert_refused(
        &out,
        2,
        "holds files that are not an earlier graphsim sweep's (notes.txt)",
    );
    assert_eq!(std::fs::read_dir(dir.join("mine")).unwrap().count(), 1);
}

/// Each level includes the one below twice: 2^9 reads of the bottom file unless the
/// number of files read is bounded; a file that includes itself nests without end unless
/// depth is.
#[test]
fn includes_are_bounded_in_files_read_and_in_depth() {
    let dir = common::scratch("includes");
    let leaf = "[model]\nname = \"l0\"\n[nodes]\ng = { domain = \"rotational\", datum = true }\na = \"rotational\"\n[parameters]\nk = { value = 1.0, unit = \"N*m/rad\" }\n[[edge]]\nid = \"s\"\ntype = \"spring\"\nfrom = \"a\"\nto = \"g\"\nvalue = \"k\"\n";
    std::fs::write(dir.join("l0.toml"), leaf).unwrap();
    for level in 1..10 {
        let include = format!(
            "\n[[include]]\nfile = \"l{}.toml\"\nnodes = {{ g = \"g\" }}\n",
            level - 1
        );
        let text = format!(
            "[model]\nname = \"l{level}\"\n[nodes]\ng = {{ domain = \"rotational\", datum = true }}\n{include}{include}"
        );
        std::fs::write(dir.join(format!("l{level}.toml")), text).unwrap();
    }
    let out = run_in(&dir, &["check", "l9.toml"]);
    assert_refused(&out, 2, "the includes read more than 256 files in all");
    std::fs::write(
        dir.join("self.toml"),
        format!("{leaf}\n[[include]]\nfile = \"self.toml\"\n"),
    )
    .unwrap();
    let out = run_in(&dir, &["check", "self.toml"]);
    assert_refused(&out, 2, "includes nest more than 8 deep");
}

/// `| head`: the reader goes away mid-output. 141 (128 + SIGPIPE), as a shell would
/// report, and no panic.
#[test]
fn a_closed_standard_output_ends_with_141() {
    let mut child = graphsim()
        .args(["family", "rc-ladder", "--stages", "5000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 7];
    std::io::Read::read_exact(child.stdout.as_mut().unwrap(), &mut first).unwrap();
    assert_eq!(&first, b"[model]");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(141), "{}", stderr(&out));
    assert!(!stderr(&out).contains("panicked"));
}

#[test]
fn a_full_standard_output_is_an_io_error() {
    let out = graphsim()
        .args(["family", "rc-ladder", "--stages", "50"])
        .stdout(std::fs::File::create("/dev/full").unwrap())
        .output()
        .unwrap();
    assert_refused(&out, 4, "cannot write to standard output");
}

/// `graphsim check … 2>&1 | head`: the reader of the diagnostics goes away. 141 again,
/// not a panic about failing to print to stderr.
#[test]
fn a_closed_standard_error_ends_with_141() {
    let dir = common::scratch("stderr");
    let edges: String = (0..3000)
        .map(|k| format!("\n[[edge]]\nid = \"e{k}\"\ntype = \"nope\"\nfrom = \"a\"\nto = \"g\"\n"))
        .collect();
    let text = format!(
        "[model]\nname = \"many_errors\"\n[nodes]\ng = {{ domain = \"rotational\", datum = true }}\na = \"rotational\"\n{edges}"
    );
    std::fs::write(dir.join("m.toml"), text).unwrap();
    let mut child = graphsim()
        .current_dir(&dir)
        .args(["check", "m.toml"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 5];
    std::io::Read::read_exact(child.stderr.as_mut().unwrap(), &mut first).unwrap();
    assert_eq!(&first, b"error");
    drop(child.stderr.take());
    assert_eq!(child.wait().unwrap().code(), Some(141));
}
