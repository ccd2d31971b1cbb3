//! `FmuBuilder` from Rust, as a user's own build would call it: a model built in code,
//! exported to an FMU whose binary stands on its own.

use graphsim_codegen::fmu::FmuBuilder;
use graphsim_core::{Edge, ModelBuilder};
use std::io::Read;
use std::path::{Path, PathBuf};

fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

fn disk() -> graphsim_core::Model {
    ModelBuilder::new("disk")
        .parameter("I", 0.5, "kg*m^2", "disk inertia")
        .parameter("k", 20.0, "N*m/rad", "spring stiffness")
        .parameter("c", 0.8, "N*m*s/rad", "damping")
        .input("F", "N*m", "applied torque")
        .node("g", "rotational")
        .datum("g")
        .node("a", "rotational")
        .edge(Edge::new("1", "spring", "a", "g").value("k"))
        .edge(Edge::new("2", "damper", "a", "g").value("c"))
        .edge(Edge::new("3", "inertia", "a", "g").value("I"))
        .edge(Edge::new("5", "torque_driver", "g", "a").value("F"))
        .build()
}

#[test]
fn a_model_built_in_rust_exports_to_a_self_contained_fmu() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fmu-builder");
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join("disk.fmu");
    let exported = FmuBuilder::new()
        .model_value(disk())
        .build_dir(Path::new(env!("CARGO_TARGET_TMPDIR")).join("fmu-export/build"))
        .export(&fmu)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(exported.identifier, "disk");
    assert_eq!(exported.bytes, std::fs::metadata(&fmu).unwrap().len());

    let mut archive = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
    let mut description = String::new();
    archive
        .by_name("modelDescription.xml")
        .unwrap()
        .read_to_string(&mut description)
        .unwrap();
    assert!(description.contains(&format!("instantiationToken=\"{}\"", exported.token)));
    assert!(description.contains(
        "name=\"I\" valueReference=\"5\" description=\"disk inertia\" causality=\"parameter\" variability=\"tunable\" start=\"0.5\" unit=\"kg*m^2\""
    ), "{description}");
    let mut binary = Vec::new();
    archive
        .by_name("binaries/x86_64-linux/disk.so")
        .unwrap()
        .read_to_end(&mut binary)
        .unwrap();
    let repository = repository().display().to_string();
    assert!(
        !binary
            .windows(repository.len())
            .any(|w| w == repository.as_bytes()),
        "the binary names the repository ({repository})"
    );
    assert!(
        !binary.windows(9).any(|w| w == b"symbolica"),
        "the binary links symbolica"
    );
    let so = dir.join("disk.so");
    std::fs::write(&so, &binary).unwrap();
    let dynamic = std::process::Command::new("readelf")
        .arg("-d")
        .arg(&so)
        .output()
        .unwrap();
    let needed: Vec<String> = String::from_utf8_lossy(&dynamic.stdout)
        .lines()
        .filter(|l| l.contains("(NEEDED)"))
        .filter_map(|l| {
            l.split('[')
                .nth(1)
                .map(|s| s.trim_end_matches(']').to_owned())
        })
        .collect();
    assert!(!needed.is_empty(), "readelf -d found no NEEDED entries");
    // The C library: libc, libm and its loader (which provides thread-local storage).
    let glibc = ["libc.so.6", "libm.so.6", "ld-linux-x86-64.so.2"];
    assert!(
        needed.iter().all(|lib| glibc.contains(&lib.as_str())),
        "the binary needs {needed:?}"
    );
}

#[test]
fn the_fmu_crate_alone_for_a_build_of_ones_own() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fmu-crate");
    let written = FmuBuilder::new()
        .model_value(disk())
        .write_crate(&dir)
        .unwrap_or_else(|e| panic!("{e}"));
    for file in [
        "Cargo.toml",
        "build.rs",
        "src/lib.rs",
        "src/model.rs",
        "modelDescription.xml",
    ] {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let library = std::fs::read_to_string(dir.join("src/lib.rs")).unwrap();
    assert!(library.contains(&format!("token: {:?}", written.token)));
    assert!(library.contains("graphsim_core::export_fmu!(DEFINITION);"));
    assert!(
        std::fs::read_to_string(dir.join("modelDescription.xml"))
            .unwrap()
            .contains(&written.token)
    );
}

#[test]
fn an_fmu_needs_an_interface_and_a_scenario_to_bake() {
    use graphsim_codegen::fmu::{FmuError, Interfaces};
    let none = FmuBuilder::new()
        .model_value(disk())
        .interfaces(Interfaces {
            model_exchange: false,
            co_simulation: false,
        })
        .write_crate(Path::new(env!("CARGO_TARGET_TMPDIR")).join("never"));
    assert!(
        matches!(none, Err(FmuError::Options(m)) if m.contains("model exchange, co-simulation or both"))
    );
    let bake = FmuBuilder::new()
        .model_value(disk())
        .bake_inputs(true)
        .write_crate(Path::new(env!("CARGO_TARGET_TMPDIR")).join("never"));
    assert!(matches!(bake, Err(FmuError::Options(m)) if m.contains("needs a scenario")));
}
