//! `graphsim draw` end to end: SVG and DOT files, a mode, a model file just written, a
//! large family, and what it refuses.

mod common;

use common::{run, scratch};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn draws_svg_and_dot_files_and_in_a_mode() {
    let dir = scratch("draw");
    let (svg, dot) = (dir.join("tc.svg"), dir.join("tc.dot"));
    let out = run(&["draw", "torque_converter", "--out", svg.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg ") && text.trim_end().ends_with("</svg>"));
    assert_eq!(text.matches("<g class=\"edge\"").count(), 29);
    let out = run(&["draw", "torque_converter", "--out", dot.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&dot).unwrap();
    assert!(text.contains("digraph \"torque_converter\"") && text.matches(" -> ").count() == 29);
    let out = run(&[
        "draw",
        "torque_converter",
        "--dot",
        "--mode",
        "22=locked,flow=backward",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("22 one_way_clutch (locked)"), "{text}");
    let out = run(&["draw", "torque_converter", "--mode", "22=free"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("22 one_way_clutch (free)"));
}

#[test]
fn draws_a_model_file_and_a_large_family() {
    let dir = scratch("draw-file");
    let model = dir.join("ladder.toml");
    let out = run(&[
        "family",
        "rc-ladder",
        "--stages",
        "600",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let svg = dir.join("ladder.svg");
    let out = run(&[
        "draw",
        model.to_str().unwrap(),
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.matches("<g class=\"node\"").count() > 600);
}

/// A long component array is drawn collapsed, within a bound on drawn edges its whole
/// drawing (`--expand`) would pass.
#[test]
fn draws_a_long_array_collapsed_unless_asked_to_expand() {
    let dir = scratch("draw-array");
    let components = common::root().join("models/components");
    std::fs::copy(components.join("rc_stage.toml"), dir.join("rc_stage.toml")).unwrap();
    let ladder = std::fs::read_to_string(components.join("rc_ladder.toml"))
        .unwrap()
        .replace("count = 3", "count = 2000");
    let model = dir.join("ladder.toml");
    std::fs::write(&model, ladder).unwrap();
    let svg = dir.join("ladder.svg");
    let args = [
        "draw",
        model.to_str().unwrap(),
        "--out",
        svg.to_str().unwrap(),
    ];
    let limit = ["--limit", "drawn_edges=1000"];
    let out = run(&[&args[..], &limit].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("stage[2] … stage[1999]") && text.contains("1998 instances, collapsed"));
    assert_eq!(text.matches("<g class=\"instance\"").count(), 2);
    let out = run(&[&args[..], &limit, &["--expand"]].concat());
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("the edges to draw is 4001, more than the limit of 1000"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn refuses_what_it_cannot_draw() {
    let dir = scratch("draw-refused");
    let cases: [(&[&str], &str); 4] = [
        (
            &["draw", "torque_converter", "--mode", "22=stuck"],
            "no mode has that; the model's modes are 22=locked,flow=forward",
        ),
        (
            &["draw", "torque_converter", "--out", "tc.png"],
            "the drawing is written as .svg or .dot",
        ),
        (
            &["--limit", "drawn_edges=10", "draw", "torque_converter"],
            "drawn_edges",
        ),
        (
            &["draw", "torque_convertor"],
            "did you mean `torque_converter`",
        ),
    ];
    for (args, wanted) in cases {
        let out = common::graphsim()
            .args(args)
            .current_dir(&*dir)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains(wanted),
            "{args:?}: `{wanted}` missing from {}",
            stderr(&out)
        );
    }
    // The model file itself is never the output.
    let model = dir.join("disk.toml");
    std::fs::copy(common::root().join("models/rotational_msd.toml"), &model).unwrap();
    let before = std::fs::read(&model).unwrap();
    let renamed = dir.join("disk.svg");
    std::fs::rename(&model, &renamed).unwrap();
    let out = run(&[
        "draw",
        renamed.to_str().unwrap(),
        "--out",
        renamed.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_eq!(std::fs::read(&renamed).unwrap(), before);
}
