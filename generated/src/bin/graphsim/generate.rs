//! `graphsim generate`: the Rust source a build script would generate, for inspection or vendoring.

use crate::EXIT_BAD_INPUT;
use crate::output::{check_file, write_or_print};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// A model file, or the name of a built-in model.
    pub model: String,
    /// Write the source here (default: standard output).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: &GenerateArgs) -> anyhow::Result<ExitCode> {
    let path = match graphsim_generated::builtin_model(&args.model) {
        Some(builtin) if !std::path::Path::new(&args.model).exists() => {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join(builtin.path)
        }
        _ => PathBuf::from(&args.model),
    };
    crate::output::protect(&graphsim_core::read_model_file(&path).files);
    if let Some(Err(refused)) = args.out.as_deref().map(|p| check_file("--out", p)) {
        return Ok(refused.report());
    }
    crate::symbolica_notice();
    let generated = graphsim_codegen::generate(&path);
    graphsim_symbolic::release();
    let source = match generated {
        Ok(s) => s,
        Err(graphsim_codegen::CodegenError::Derive { path, source }) => {
            let map = graphsim_core::read_model_file(&path).source;
            return Ok(crate::input::derivation_failed(&source, &map));
        }
        Err(e @ graphsim_codegen::CodegenError::Io { .. }) => {
            crate::errln!("error: {e}");
            return Ok(ExitCode::from(crate::EXIT_IO));
        }
        Err(
            e @ (graphsim_codegen::CodegenError::Model { .. }
            | graphsim_codegen::CodegenError::Name { .. }
            | graphsim_codegen::CodegenError::OverLimit(_)),
        ) => {
            crate::errln!("error: {e}");
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
        Err(e) => {
            crate::errln!("error: {e}");
            return Ok(ExitCode::FAILURE);
        }
    };
    write_or_print(args.out.as_deref(), &source)?;
    Ok(ExitCode::SUCCESS)
}
