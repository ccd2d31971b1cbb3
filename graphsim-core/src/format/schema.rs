//! The model file's schema: what serde reads, every entry with its span in the file.

use crate::vocabulary::Method;
use indexmap::IndexMap;
use serde::{Deserialize, Deserializer};
use toml::{Spanned, Value};

/// A scalar written as a string or as a number, kept as text: ids (`id = 5` and
/// `id = "5"` are the same edge) and expressions (`value = 0.106` or `value = "Ip"`).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Text(pub(super) String);

impl<'de> Deserialize<'de> for Text {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Text, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Text;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a string or a number")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Text, E> {
                Ok(Text(v.to_owned()))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Text, E> {
                Ok(Text(v.to_string()))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Text, E> {
                Ok(Text(v.to_string()))
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Text, E> {
                Ok(Text(number_text(v)))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

pub(super) fn number_text(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        // Not an expression; validation reports it as an unknown name with its place.
        v.to_string()
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileModel {
    pub(super) model: Option<Spanned<HeaderFile>>,
    #[serde(default)]
    pub(super) domain: Vec<Spanned<DomainFile>>,
    #[serde(default)]
    pub(super) parameters: IndexMap<String, Spanned<ParameterFile>>,
    #[serde(default)]
    pub(super) inputs: IndexMap<String, Spanned<InputFile>>,
    #[serde(default)]
    pub(super) nodes: IndexMap<String, Spanned<Value>>,
    #[serde(default)]
    pub(super) edge: Vec<Spanned<EdgeFile>>,
    #[serde(default)]
    pub(super) transducer: Vec<Spanned<TransducerFile>>,
    #[serde(default)]
    pub(super) switch: Vec<Spanned<SwitchFile>>,
    #[serde(default)]
    pub(super) coefficients: IndexMap<String, Spanned<Value>>,
    #[serde(default)]
    pub(super) variables: IndexMap<String, Spanned<VariableFile>>,
    #[serde(default)]
    pub(super) outputs: IndexMap<String, Spanned<Value>>,
    pub(super) tree: Option<Spanned<TreeFile>>,
    #[serde(default)]
    pub(super) scenarios: IndexMap<String, Spanned<ScenarioFile>>,
    pub(super) characteristic: Option<Spanned<CharacteristicFile>>,
    #[serde(default)]
    pub(super) figures: IndexMap<String, Spanned<FigureFile>>,
    #[serde(default)]
    pub(super) include: Vec<Spanned<IncludeFile>>,
    #[serde(default)]
    pub(super) component: Vec<Spanned<ComponentFile>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ComponentFile {
    pub(super) name: String,
    pub(super) file: String,
    /// Instances `name[1]` … `name[count]`, each with `i` its index.
    pub(super) count: Option<i64>,
    /// Parameter → a number, or an expression of the parent's names.
    #[serde(default)]
    pub(super) parameters: IndexMap<String, Value>,
    /// Input → an expression of the parent's names.
    #[serde(default)]
    pub(super) inputs: IndexMap<String, String>,
    /// The component's node → the parent's node it is.
    #[serde(default)]
    pub(super) nodes: IndexMap<String, String>,
    /// Instance index → its own bindings, over the array's.
    #[serde(default)]
    pub(super) at: IndexMap<String, BindingsFile>,
}

/// One instance's own bindings, over its array's.
#[derive(Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
pub(super) struct BindingsFile {
    #[serde(default)]
    pub(super) parameters: IndexMap<String, Value>,
    #[serde(default)]
    pub(super) inputs: IndexMap<String, String>,
    #[serde(default)]
    pub(super) nodes: IndexMap<String, String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FigureFile {
    pub(super) title: String,
    pub(super) x: String,
    pub(super) x_label: String,
    pub(super) y_label: String,
    pub(super) curves: Vec<CurveFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CurveFile {
    pub(super) output: String,
    pub(super) label: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct IncludeFile {
    pub(super) file: Spanned<String>,
    /// Included node → node of this model it becomes.
    #[serde(default)]
    pub(super) nodes: IndexMap<String, String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CharacteristicFile {
    pub(super) input: Spanned<ShaftFile>,
    pub(super) output: Spanned<ShaftFile>,
    pub(super) input_speed: Spanned<f64>,
    #[serde(default)]
    pub(super) guess: IndexMap<String, Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ShaftFile {
    pub(super) speed: Spanned<String>,
    pub(super) torque: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct HeaderFile {
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DomainFile {
    pub(super) name: String,
    pub(super) through: VariableFileDef,
    pub(super) across: VariableFileDef,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct VariableFileDef {
    pub(super) name: String,
    pub(super) symbol: String,
    #[serde(default)]
    pub(super) unit: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ParameterFile {
    pub(super) value: f64,
    #[serde(default)]
    pub(super) unit: String,
    #[serde(default)]
    pub(super) description: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct InputFile {
    #[serde(default)]
    pub(super) unit: String,
    #[serde(default)]
    pub(super) description: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EdgeFile {
    pub(super) id: Spanned<Text>,
    #[serde(default)]
    pub(super) name: String,
    #[serde(rename = "type")]
    pub(super) type_name: Spanned<String>,
    pub(super) from: Spanned<Text>,
    pub(super) to: Spanned<Text>,
    pub(super) value: Option<Spanned<Text>>,
    pub(super) gives: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TransducerFile {
    pub(super) id: Spanned<Text>,
    #[serde(default)]
    pub(super) name: String,
    #[serde(rename = "type")]
    pub(super) type_name: Spanned<String>,
    pub(super) edges: Spanned<Vec<Text>>,
    pub(super) value: Spanned<Text>,
    pub(super) domains: Option<Spanned<Vec<String>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SwitchFile {
    pub(super) name: String,
    pub(super) condition: Spanned<Text>,
    pub(super) modes: Vec<String>,
    #[serde(default)]
    pub(super) description: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct VariableFile {
    pub(super) edge: Text,
    pub(super) variable: Spanned<String>,
    #[serde(default)]
    pub(super) description: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TreeFile {
    pub(super) branches: Option<Vec<Spanned<Text>>>,
    #[serde(default)]
    pub(super) prefer: Vec<Spanned<Text>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ScenarioFile {
    #[serde(default)]
    pub(super) description: String,
    #[serde(default)]
    pub(super) t_start: f64,
    #[serde(default)]
    pub(super) inputs: IndexMap<String, Spanned<Value>>,
    #[serde(default)]
    pub(super) initial: IndexMap<String, Spanned<f64>>,
    #[serde(default)]
    pub(super) modes: IndexMap<String, Spanned<String>>,
    pub(super) stop: Spanned<StopFile>,
    pub(super) solver: Option<SolverFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct StopFile {
    pub(super) t_end: f64,
    pub(super) when: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SolverFile {
    pub(super) method: Option<Method>,
    pub(super) rtol: Option<f64>,
    pub(super) atol: Option<f64>,
    pub(super) max_steps: Option<u64>,
    pub(super) output_step: Option<f64>,
}
