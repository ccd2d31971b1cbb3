//! `graphsim family`: a scalable model family written as a model file.

use crate::EXIT_BAD_INPUT;
use crate::output::{check_file, write_or_print};
use graphsim_core::families::{FAMILIES, family};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct FamilyArgs {
    /// rc-ladder, stiff-rc-ladder, msd-chain or rotational-chain.
    pub kind: String,
    /// How many stages (RC sections, or bodies).
    #[arg(long)]
    pub stages: usize,
    /// Write the model file here; printed on stdout otherwise.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: &FamilyArgs, context: &crate::input::Context) -> anyhow::Result<ExitCode> {
    let limits = context.limits();
    if let Err(e) = limits.check("family_stages", "--stages", args.stages as u64) {
        crate::errln!("error: {e}");
        return Ok(ExitCode::from(EXIT_BAD_INPUT));
    }
    if let Some(Err(refused)) = args.out.as_deref().map(|p| check_file("--out", p)) {
        return Ok(refused.report());
    }
    let model = match family(&args.kind, args.stages) {
        Ok(model) => model,
        Err(_) => {
            crate::errln!(
                "error: `{}` with {} stages is not a family graphsim builds; the families are {} (1 stage or more)",
                args.kind,
                args.stages,
                FAMILIES.join(", ")
            );
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
    };
    let text = graphsim_core::write_model(&model);
    write_or_print(args.out.as_deref(), &text)?;
    Ok(ExitCode::SUCCESS)
}
