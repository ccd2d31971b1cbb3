//! `graphsim generate`: the Rust source a build script would generate, for inspection or vendoring.

use crate::EXIT_BAD_INPUT;
use crate::output::{check_file, write_or_print};
use graphsim_codegen::CodegenError;
use graphsim_core::Limits;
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

pub fn run(args: &GenerateArgs, context: &crate::input::Context) -> anyhow::Result<ExitCode> {
    let path = model_path(&args.model, context.limits());
    if let Some(Err(refused)) = args.out.as_deref().map(|p| check_file("--out", p)) {
        return Ok(refused.report());
    }
    crate::symbolica_notice();
    let options = context.derive(graphsim_symbolic::Options::default());
    let generated = graphsim_codegen::generate_with(&path, options);
    graphsim_symbolic::release();
    match generated {
        Ok(source) => {
            write_or_print(args.out.as_deref(), &source)?;
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => Ok(codegen_failed(e, context.limits())),
    }
}

/// The file of a model a command names (a built-in model's is its shipped file), its
/// files protected from being overwritten by the command's outputs.
pub fn model_path(name: &str, limits: &Limits) -> PathBuf {
    let path = graphsim_app::model_file(name);
    crate::output::protect(&graphsim_core::read_model_file_within(&path, limits).files);
    path
}

/// A failed code generation reported with its exit code.
pub fn codegen_failed(error: CodegenError, limits: &Limits) -> ExitCode {
    let code = match &error {
        CodegenError::Derive { path, source } => {
            let map = graphsim_core::read_model_file_within(path, limits).source;
            return crate::input::derivation_failed(source, &map);
        }
        CodegenError::Io { .. } => crate::EXIT_IO,
        CodegenError::Model { .. } | CodegenError::Name { .. } | CodegenError::OverLimit(_) => {
            EXIT_BAD_INPUT
        }
        _ => 1,
    };
    crate::errln!("error: {error}");
    ExitCode::from(code)
}
