//! `graphsim generate`: the Rust source a build script would generate, for inspection or vendoring.

use crate::EXIT_BAD_INPUT;
use crate::input::write_or_print;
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
    crate::symbolica_notice();
    let source = match graphsim_codegen::generate(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
    };
    write_or_print(args.out.as_deref(), &source)?;
    Ok(ExitCode::SUCCESS)
}
