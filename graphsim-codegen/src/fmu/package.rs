//! The FMU crate on disk, its build with cargo, and the zip.

use super::{Exported, FmuCrate, FmuError, Options, Packaged, TOKEN_PLACEHOLDER};
use crate::Derived;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The model identifier (the binary's name): the model name as a C identifier.
pub(super) fn identifier(model: &str) -> String {
    let mut id: String = model
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if !id.starts_with(|c: char| c.is_ascii_alphabetic()) {
        id.insert_str(0, "fmu_");
    }
    id
}

/// Where graphsim-core's source is (the FMU crate links it): `given`, else beside this
/// crate's.
fn core_dir(given: Option<&Path>) -> Result<PathBuf, FmuError> {
    let dir = given.map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../graphsim-core"),
        Path::to_owned,
    );
    dir.canonicalize().map_err(|e| {
        FmuError::Options(format!(
            "graphsim-core's source, which the FMU's binary is built from, is not at {} ({e}); give its folder (GRAPHSIM_CORE_DIR, or FmuBuilder::core_dir)",
            dir.display()
        ))
    })
}

pub(super) fn write_crate(
    derived: &Derived,
    options: &Options,
    dir: &Path,
) -> Result<FmuCrate, FmuError> {
    let dir = &std::path::absolute(dir).map_err(FmuError::io(dir))?;
    let source = derived.source()?;
    let (system, layout) = super::interpreted(derived)?;
    let id = identifier(&derived.graph.model().name);
    let draft = super::description::write(derived, &system, &layout, options, &id)
        .map_err(FmuError::io(&dir.join("modelDescription.xml")))?;
    let token = token(&draft, &source, options);
    let description = draft.replace(TOKEN_PLACEHOLDER, &token);
    let core = core_dir(options.core_dir.as_deref())?;
    let files = [
        ("Cargo.toml", manifest(&id, &core)),
        ("src/lib.rs", library(derived, options, &id, &token)),
        ("build.rs", BUILD_SCRIPT.to_owned()),
        ("src/model.rs", source),
        ("modelDescription.xml", description.clone()),
    ];
    for (name, text) in &files {
        write_if_changed(&dir.join(name), text)?;
    }
    write_if_changed(&dir.join(".cargo/config.toml"), &config(&core, dir))?;
    // The versions graphsim itself was built and tested with, so that the build needs
    // nothing the machine does not already have.
    let lock = core.join("../Cargo.lock");
    if let Ok(text) = std::fs::read_to_string(&lock) {
        write_if_changed(&dir.join("Cargo.lock"), &text)?;
    }
    Ok(FmuCrate {
        dir: dir.to_owned(),
        identifier: id,
        token,
        description,
        read: derived.read.clone(),
    })
}

/// A GUID-shaped hash of everything the FMU is made of.
fn token(description: &str, source: &str, options: &Options) -> String {
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    (description, source, format!("{options:?}")).hash(&mut hasher);
    let a = hasher.finish();
    env!("CARGO_PKG_VERSION").hash(&mut hasher);
    let b = hasher.finish();
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// The FMU crate's build script: it links the unwinder statically (GCC's `libgcc_eh`
/// in place of `libgcc_s`, which Rust's standard library asks for by name), so that the
/// binary needs nothing beyond libc and libm on the importer's machine. Where the
/// archive is not found, the binary links `libgcc_s` as any Rust library does.
const BUILD_SCRIPT: &str = r#"//! Links the unwinder statically (written by graphsim).
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let gnu = std::env::var("CARGO_CFG_TARGET_ENV").is_ok_and(|env| env == "gnu");
    let Some(out) = std::env::var_os("OUT_DIR").map(PathBuf::from) else {
        return;
    };
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".to_owned());
    let Ok(found) = std::process::Command::new(compiler)
        .arg("-print-file-name=libgcc_eh.a")
        .output()
    else {
        return;
    };
    let archive = PathBuf::from(String::from_utf8_lossy(&found.stdout).trim());
    if gnu && archive.is_absolute() && std::fs::copy(&archive, out.join("libgcc_s.a")).is_ok() {
        println!("cargo:rustc-link-search=native={}", out.display());
    }
}
"#;

/// Cargo's settings for the FMU crate (read from its directory, where the build runs):
/// the source paths compiled into panic messages are shortened, so that the binary names
/// no directory of the machine that built it. The flags name the directory the FMU crates
/// share, not the crate's own, so that every export builds graphsim-core with the same
/// flags (once).
fn config(core: &Path, dir: &Path) -> String {
    let remap = |from: &Path, to: &str| format!("\"--remap-path-prefix={}={to}\"", from.display());
    format!(
        "# Written by graphsim with the FMU crate.\n[build]\nrustflags = [{}, {}]\n",
        remap(core, "graphsim-core"),
        remap(dir.parent().unwrap_or(dir), "fmu")
    )
}

fn manifest(id: &str, core: &Path) -> String {
    format!(
        r#"# The FMU crate of model `{id}`, written by graphsim {version} (`graphsim fmu`).
# Edit the model, not this crate: graphsim writes it anew on every export.
[package]
name = "graphsim-fmu-{id}"
version = "0.1.0"
edition = "2024"
publish = false

[lib]
name = "{id}"
crate-type = ["cdylib"]

[dependencies]
graphsim-core = {{ path = {core:?} }}

[profile.release]
# Unwinding, so that every exported function can catch a panic before it reaches the
# importer.
panic = "unwind"

[workspace]
"#,
        version = env!("CARGO_PKG_VERSION"),
        core = core.display().to_string(),
    )
}

fn library(derived: &Derived, options: &Options, id: &str, token: &str) -> String {
    let interfaces = options.interfaces;
    format!(
        r#"//! The FMU of model `{id}` ({model:?}), written by graphsim: its generated simulator
//! behind the FMI 3.0 C API of `graphsim_core::fmi`.

// The module's embedding functions (`run`, `simulation`) are for Rust programs.
#[allow(dead_code)]
mod model;

fn make() -> Box<dyn graphsim_core::sim::HybridSystem + Send> {{
    Box::new(model::Simulator::default())
}}

static DEFINITION: graphsim_core::fmi::Definition = graphsim_core::fmi::Definition {{
    token: {token:?},
    interfaces: graphsim_core::fmi::Interfaces {{
        model_exchange: {me},
        co_simulation: {cs},
    }},
    make,
    origin: model::ORIGIN,
    model: model::MODEL,
    scenario: {scenario:?},
    bake_inputs: {bake},
}};

graphsim_core::export_fmu!(DEFINITION);
"#,
        model = derived.graph.model().description,
        me = interfaces.model_exchange,
        cs = interfaces.co_simulation,
        scenario = options.scenario,
        bake = options.bake_inputs,
    )
}

/// Writes a file unless it already holds `text` (an unchanged crate is not rebuilt).
fn write_if_changed(path: &Path, text: &str) -> Result<(), FmuError> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return Ok(());
    }
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(FmuError::io(parent))?;
    }
    std::fs::write(path, text).map_err(FmuError::io(path))
}

/// Builds the crate's `cdylib` (release), offline first: graphsim's own dependencies
/// are all it needs, and they are on the machine that built graphsim.
pub(super) fn build(fmu_crate: &FmuCrate, target: &Path) -> Result<PathBuf, FmuError> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let run = |offline: bool| {
        let mut command = Command::new(&cargo);
        command
            .current_dir(&fmu_crate.dir)
            .arg("build")
            .arg("--release")
            .arg("--quiet")
            .arg("--manifest-path")
            .arg(fmu_crate.dir.join("Cargo.toml"))
            .arg("--target-dir")
            .arg(target)
            .env_remove("CARGO_TARGET_DIR")
            .env_remove("CARGO_BUILD_TARGET_DIR");
        if offline {
            command.arg("--offline");
        }
        command.output()
    };
    let mut output = run(true).map_err(|e| FmuError::Build {
        dir: fmu_crate.dir.clone(),
        log: format!("cannot run cargo ({}): {e}", cargo.to_string_lossy()),
    })?;
    let missing_offline =
        !output.status.success() && String::from_utf8_lossy(&output.stderr).contains("offline");
    if let Some(online) = missing_offline.then(|| run(false).ok()).flatten() {
        output = online;
    }
    if !output.status.success() {
        let log = String::from_utf8_lossy(&output.stderr);
        let tail: Vec<&str> = log.lines().rev().take(60).collect();
        return Err(FmuError::Build {
            dir: fmu_crate.dir.clone(),
            log: tail.into_iter().rev().collect::<Vec<_>>().join("\n"),
        });
    }
    Ok(target
        .join("release")
        .join(format!("lib{}.so", fmu_crate.identifier)))
}

/// The FMU as bytes: the description and the binary, zipped.
pub(super) fn zip(fmu_crate: &FmuCrate, binary: &Path) -> Result<Packaged, FmuError> {
    use std::io::Write;
    let so = std::fs::read(binary).map_err(FmuError::io(binary))?;
    let mut archive = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let name = format!("binaries/x86_64-linux/{}.so", fmu_crate.identifier);
    let failed = |e: zip::result::ZipError| FmuError::Io {
        path: binary.to_owned(),
        source: std::io::Error::other(e),
    };
    for (entry, bytes) in [
        ("modelDescription.xml", fmu_crate.description.as_bytes()),
        (name.as_str(), so.as_slice()),
    ] {
        archive.start_file(entry, options).map_err(failed)?;
        archive.write_all(bytes).map_err(FmuError::io(binary))?;
    }
    let bytes = archive.finish().map_err(failed)?.into_inner();
    Ok(Packaged {
        bytes,
        identifier: fmu_crate.identifier.clone(),
        token: fmu_crate.token.clone(),
        read: fmu_crate.read.clone(),
    })
}

/// Writes an FMU through a temporary file beside it, so a failure leaves no half FMU.
pub(super) fn write(packaged: Packaged, fmu: &Path) -> Result<Exported, FmuError> {
    graphsim_core::write_atomically(fmu, &packaged.bytes).map_err(FmuError::io(fmu))?;
    Ok(Exported {
        path: fmu.to_owned(),
        bytes: packaged.bytes.len() as u64,
        identifier: packaged.identifier,
        token: packaged.token,
        read: packaged.read,
    })
}
