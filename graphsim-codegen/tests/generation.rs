//! The generated source: deterministic, and reviewed like code through a committed snapshot.

use std::path::{Path, PathBuf};

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(format!("{name}.toml"))
}

#[test]
fn generating_twice_gives_byte_identical_source() {
    for name in ["torque_converter", "rotational_msd", "rlc_network"] {
        let a = graphsim_codegen::generate(&model(name)).unwrap();
        let b = graphsim_codegen::generate(&model(name)).unwrap();
        assert!(a == b, "{name}: two generations differ");
    }
}

/// The torque converter's generated simulator, committed in `tests/snapshots/`. After an
/// intended change, regenerate with `GRAPHSIM_UPDATE_SNAPSHOTS=1` and review the diff.
#[test]
fn torque_converter_source_matches_the_snapshot() {
    let source = graphsim_codegen::generate(&model("torque_converter")).unwrap();
    let snapshot =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/torque_converter.rs");
    if std::env::var_os("GRAPHSIM_UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&snapshot, &source).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&snapshot).unwrap_or_default();
    if committed != source {
        let line = committed
            .lines()
            .zip(source.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(committed.lines().count());
        panic!(
            "the generated torque-converter source differs from {} from line {}; if the change is intended, \
             run `GRAPHSIM_UPDATE_SNAPSHOTS=1 cargo test -p graphsim-codegen` and review the diff",
            snapshot.display(),
            line + 1
        );
    }
}

#[test]
fn a_bad_model_is_an_error_naming_the_file() {
    let dir = std::env::temp_dir().join(format!("graphsim-codegen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(
        &path,
        "[model]\nname = \"bad\"\n[nodes]\ng = \"rotational\"\n",
    )
    .unwrap();
    let err = graphsim_codegen::generate(&path).unwrap_err().to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(err.contains("bad.toml"), "{err}");
}

/// A directory of its own for one test, removed afterwards.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("graphsim-codegen-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn ladder_named(name: &str) -> graphsim_core::Model {
    let mut ladder = graphsim_core::families::rc_ladder(2);
    ladder.name = name.to_owned();
    ladder
}

/// `Ladder.rs` and `ladder.rs` are one file on macOS and Windows: the second model would
/// silently replace the first.
#[test]
fn two_models_whose_names_differ_only_in_case_are_refused() {
    let dir = scratch("case");
    let err = graphsim_codegen::Builder::new()
        .model_value(ladder_named("Ladder"))
        .model_value(ladder_named("ladder"))
        .out_dir(&dir)
        .generate_without_directives()
        .unwrap_err();
    assert!(
        matches!(&err, graphsim_codegen::CodegenError::Name { name, .. } if name == "ladder"),
        "{err}"
    );
    assert!(err.to_string().contains("other letter case"), "{err}");
    assert_eq!(files_in(&dir), ["Ladder.rs"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A model's name becomes a file name in the build's OUT_DIR: one with a path in it is
/// refused before anything is written, in OUT_DIR or beside it.
#[test]
fn a_model_name_with_a_path_in_it_writes_nothing() {
    let dir = scratch("path");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let err = graphsim_codegen::Builder::new()
        .model_value(ladder_named("../escaped"))
        .out_dir(&out)
        .generate_without_directives()
        .unwrap_err();
    let diagnostics = err.diagnostics();
    assert!(
        diagnostics.iter().any(|d| d.code == "bad-model-name"),
        "{err}"
    );
    assert_eq!(files_in(&dir), ["out"]);
    assert!(files_in(&out).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Equations can come from elsewhere than `check` (IR read back from JSON, say): names
/// that cannot be Rust are an error, not a panic inside the code generator.
fn derived(name: &str) -> (graphsim_core::Model, graphsim_core::equations::Equations) {
    let loaded = graphsim_core::read_model_file(&model(name));
    let model = loaded.model.unwrap();
    let graph = graphsim_core::check(&model).graph.unwrap();
    let equations = graphsim_symbolic::derive(&graph).unwrap();
    (model, equations)
}

#[test]
fn equations_with_names_rust_cannot_take_are_an_error() {
    let (model, equations) = derived("rotational_msd");
    for (bad, why) in [
        ("self", "keeps even as a raw identifier"),
        ("crate", "keeps even as a raw identifier"),
        ("two words", "not an identifier"),
        ("", "not an identifier"),
        ("k", "two parameters have this name"),
    ] {
        let mut changed = equations.clone();
        let old = std::mem::replace(&mut changed.parameters[0].name, bad.to_owned());
        for mode in &mut changed.modes {
            for s in mode.sensitivities.iter_mut().filter(|s| s.parameter == old) {
                s.parameter = bad.to_owned();
            }
        }
        let err = graphsim_codegen::source(&changed, &model, "", "m.toml").unwrap_err();
        assert!(
            matches!(&err, graphsim_codegen::CodegenError::Name { name, .. } if name == bad),
            "{bad}: {err}"
        );
        assert!(err.to_string().contains(why), "{bad}: {err}");
    }
}

/// IR that does not fit together (edited JSON, say) is refused by both consumers with
/// what is wrong, instead of indexing out of bounds or allocating without end.
#[test]
fn equations_that_do_not_fit_together_are_an_error() {
    use graphsim_core::equations::{Equations, Op, Slot};
    let (model, equations) = derived("rotational_msd");
    type Break = fn(&mut Equations);
    let breaks: [(&str, Break, &str); 6] = [
        (
            "slot",
            |e| e.modes[0].tapes.dynamics.instructions[0].op = Op::Copy(Slot::Input(10_000)),
            "instruction 0",
        ),
        (
            "temporaries",
            |e| e.modes[0].tapes.outputs.temps = usize::MAX,
            "temporaries",
        ),
        (
            "power",
            |e| e.modes[0].tapes.dynamics.instructions[0].op = Op::Powi(Slot::Input(0), i64::MIN),
            "power",
        ),
        ("layout", |e| e.modes[0].layout.states += 1, "layout"),
        (
            "sensitivity",
            |e| e.modes[0].sensitivities[0].parameter = "nope".to_owned(),
            "`nope`",
        ),
        (
            "matrix",
            |e| e.modes[0].mass_matrix.entries[0].row = 99,
            "outside",
        ),
    ];
    for (what, break_it, wanted) in breaks {
        let mut broken = equations.clone();
        break_it(&mut broken);
        let err = graphsim_codegen::source(&broken, &model, "", "m.toml").unwrap_err();
        assert!(
            matches!(err, graphsim_codegen::CodegenError::Inconsistent(_)),
            "{what}: {err}"
        );
        assert!(err.to_string().contains(wanted), "{what}: {err}");
        let err = graphsim_core::sim::InterpretedSystem::new(broken).unwrap_err();
        assert!(err.to_string().contains(wanted), "{what}: {err}");
    }
}

/// The rotational_msd equations with its three parameters renamed `names`.
fn renamed(names: [&str; 3]) -> Result<String, graphsim_codegen::CodegenError> {
    let (model, mut equations) = derived("rotational_msd");
    for (p, name) in equations.parameters.iter_mut().zip(names) {
        let old = std::mem::replace(&mut p.name, name.to_owned());
        for mode in &mut equations.modes {
            for s in mode.sensitivities.iter_mut().filter(|s| s.parameter == old) {
                s.parameter = name.to_owned();
            }
        }
    }
    graphsim_codegen::source(&equations, &model, "", "m.toml")
}

/// A component's parameters become fields of `Params` without two sharing one: `a.b_c`
/// and `a_b.c`, which one `_` for every `.` would make one, are two fields; a name that
/// still becomes another's field is refused, not generated wrong.
#[test]
fn dotted_parameter_names_become_fields_of_their_own() {
    let source = renamed(["a.b_c", "a_b.c", "stage[3].R"]).unwrap();
    for field in ["pub a__b_c: f64", "pub a_b__c: f64", "pub stage_3__R: f64"] {
        assert!(source.contains(field), "{field}");
    }
    for name in ["\"a.b_c\"", "\"a_b.c\"", "\"stage[3].R\""] {
        assert!(source.contains(name), "set() knows {name}");
    }
    let err = renamed(["a.b", "a__b", "c"]).unwrap_err();
    assert!(err.to_string().contains("same field of `Params`"), "{err}");
}

/// A model of components: the build script reruns when the component's file changes too,
/// and its simulator's source is written with the components' parameters as fields.
#[test]
fn the_builder_watches_every_component_file() {
    let dir = scratch("components");
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/components");
    let generated = graphsim_codegen::Builder::new()
        .model(models.join("two_disks.toml"))
        .out_dir(&dir)
        .generate_without_directives()
        .expect("generates");
    assert_eq!(
        generated.read,
        vec![
            models.join("two_disks.toml"),
            models.join("disk_stage.toml")
        ]
    );
    let source = std::fs::read_to_string(&generated.written[0]).unwrap();
    assert!(
        source.contains("pub second__I: f64"),
        "the instances' parameters"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
