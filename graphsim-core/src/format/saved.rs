//! A model's derived equations saved beside the model itself, so that another process or
//! machine (a Dask worker, a colleague's laptop) runs the model through the interpreter
//! with no derivation and no symbolica.
//!
//! The file is JSON: `{"format": "graphsim-equations", "version": 1, "model": <the model
//! as TOML, includes joined>, "equations": <the equations IR>}`. Reading it checks the
//! model as a model file is checked and the IR as the interpreter checks it, and that the
//! two belong together.

use crate::Limits;
use crate::diagnostic::Diagnostic;
use crate::equations::Equations;
use crate::model::Model;
use serde::{Deserialize, Serialize};
use std::path::Path;

const FORMAT: &str = "graphsim-equations";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct SavedFile {
    format: String,
    version: u32,
    model: String,
    equations: Equations,
}

/// What reading a saved equations file found wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SavedEquationsError {
    #[error("{path}: {reason}")]
    Read { path: String, reason: String },
    #[error("{path}: not a graphsim equations file ({reason})")]
    Format { path: String, reason: String },
    /// The model inside does not read or check; each diagnostic says where.
    #[error("{path}: the model it holds is not valid: {}", .diagnostics.iter().map(|d| d.message.as_str()).collect::<Vec<_>>().join("; "))]
    Model {
        path: String,
        diagnostics: Vec<Diagnostic>,
    },
    #[error("{path}: the equations do not fit the model it holds: {reason}")]
    Mismatch { path: String, reason: String },
}

/// The file's text for `model` and its `equations`.
pub fn saved_equations(model: &Model, equations: &Equations) -> String {
    let file = SavedFile {
        format: FORMAT.to_owned(),
        version: VERSION,
        model: super::write_model(model),
        equations: equations.clone(),
    };
    serde_json::to_string(&file).expect("the IR is plain data")
}

/// Reads a file [`saved_equations`] wrote: the model and its equations, both checked
/// within `limits`.
pub fn read_saved_equations(
    path: &Path,
    limits: &Limits,
) -> Result<(Model, Equations), SavedEquationsError> {
    let shown = path.display().to_string();
    let bytes = super::read_bounded(path, limits).map_err(|e| SavedEquationsError::Read {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    parse_saved_equations(&shown, &bytes, limits)
}

/// [`read_saved_equations`] of bytes already read; `origin` names them in messages.
pub fn parse_saved_equations(
    origin: &str,
    bytes: &[u8],
    limits: &Limits,
) -> Result<(Model, Equations), SavedEquationsError> {
    let format = |reason: String| SavedEquationsError::Format {
        path: origin.to_owned(),
        reason,
    };
    let file: SavedFile = serde_json::from_slice(bytes).map_err(|e| format(e.to_string()))?;
    if file.format != FORMAT || file.version != VERSION {
        return Err(format(format!(
            "it says format `{}` version {}; this graphsim reads `{FORMAT}` version {VERSION}",
            file.format, file.version
        )));
    }
    let path = Path::new(origin);
    let loaded =
        super::parse_model_with(path, &file.model, &|p| super::read_text(p, limits), limits);
    let (graph, diagnostics) = loaded.checked_with(&crate::CheckOptions::default().within(*limits));
    let Some(graph) = graph else {
        return Err(SavedEquationsError::Model {
            path: origin.to_owned(),
            diagnostics,
        });
    };
    let model = graph.model().clone();
    let mismatch = |reason: String| SavedEquationsError::Mismatch {
        path: origin.to_owned(),
        reason,
    };
    file.equations
        .check_consistency()
        .map_err(|e| mismatch(e.to_string()))?;
    fits(&model, &file.equations).map_err(mismatch)?;
    Ok((model, file.equations))
}

/// The equations name the model's parameters and inputs, in its order.
fn fits(model: &Model, equations: &Equations) -> Result<(), String> {
    if equations.model != model.name {
        return Err(format!(
            "they are model `{}`'s, the model is `{}`",
            equations.model, model.name
        ));
    }
    let parameters: Vec<&str> = model.parameters.iter().map(|p| p.name.as_str()).collect();
    let derived: Vec<&str> = equations
        .parameters
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    if parameters != derived {
        return Err(format!(
            "their parameters are {derived:?}, the model's {parameters:?}"
        ));
    }
    let inputs: Vec<&str> = model.inputs.iter().map(|u| u.name.as_str()).collect();
    let derived: Vec<&str> = equations.inputs.iter().map(|u| u.name.as_str()).collect();
    if inputs != derived {
        return Err(format!(
            "their inputs are {derived:?}, the model's {inputs:?}"
        ));
    }
    Ok(())
}
