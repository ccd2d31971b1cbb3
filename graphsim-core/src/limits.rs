//! Every size a user controls, bounded, so that a hostile or mistaken input is refused
//! with a message before it allocates or computes without end.
//!
//! The defaults are generous: the 10,000-stage families, the shipped models and the
//! benchmarks are far inside them. Limits are a value passed to what they bound (the
//! load, the check, a run's plan, the derivation's options), never a setting of the
//! process: a front end makes them once, at its edge, from the environment
//! ([`Limits::from_env`]: `GRAPHSIM_LIMIT_<NAME>=<value>`, e.g. `GRAPHSIM_LIMIT_MODES=4096`)
//! and, in the `graphsim` binary, `--limit NAME=VALUE`. What reads a limit names it in its
//! error, so a user who needs more knows which one to raise.

/// The bounds in force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct Limits {
    /// Bytes of one file read: a model, an included model, a table.
    pub file_bytes: u64,
    /// Files one model's `[[include]]`s and `[[component]]`s read in all, nested ones
    /// counted.
    pub include_files: usize,
    /// How deep components may nest (a gearbox of gear stages of gears is three).
    pub component_depth: usize,
    /// Instances one `[[component]]` array makes (`count`).
    pub instances: u64,
    /// Edges a model has once its includes are joined.
    pub edges: usize,
    /// Modes a model's two-mode elements and switches multiply into.
    pub modes: usize,
    /// Nesting of one expression: parentheses, calls, signs and powers.
    pub expression_depth: usize,
    /// Bytes of one expression as written.
    pub expression_bytes: usize,
    /// Bytes of the coefficients of one mode once each is written out in terms of the
    /// others it names (a chain of coefficients each using the last twice doubles).
    pub coefficient_bytes: usize,
    /// Bytes of the model's expressions times its modes: each mode derives every one.
    pub derived_bytes: u64,
    /// Bytes of one equation while a mode is solved (substitution in an algebraic loop
    /// can multiply it at every step).
    pub equation_bytes: usize,
    /// States of a mode that a dense factorization takes at every evaluation
    /// (sensitivities, linear models, a mass matrix the sparse solve cannot pivot): the work grows as
    /// the cube, so past this a run would take hours.
    pub dense_states: usize,
    /// Tape instructions of a generated simulator, all modes together: generating code
    /// holds each one's tokens at once.
    pub generated_instructions: usize,
    /// Points of one run's output grid.
    pub grid_points: u64,
    /// Values one run stores: samples times outputs.
    pub stored_values: u64,
    /// Steps a scenario or a flag may allow one run.
    pub steps: u64,
    /// Runs of one sweep.
    pub sweep_runs: u64,
    /// Points of one characteristic.
    pub characteristic_points: usize,
    /// Stages of a family.
    pub family_stages: usize,
    /// Edges `graphsim draw` draws: past this a drawing is no picture anyone can read,
    /// only a large file.
    pub drawn_edges: usize,
    /// Values a report embeds (samples times columns): past this the file is more than a
    /// browser opens with ease.
    pub report_values: u64,
    /// Repetitions of one run (`--repeat`).
    pub repeats: u64,
    /// Threads of one sweep (`--jobs`).
    pub threads: usize,
}

/// Each limit by the name users give it, with its default: one list for the environment,
/// the command line, the messages and the README.
const NAMES: [(&str, u64); 23] = [
    ("file_bytes", 64 << 20),
    ("include_files", 256),
    ("component_depth", 16),
    ("instances", 1_000_000),
    ("edges", 1_000_000),
    ("modes", 256),
    ("expression_depth", 200),
    ("expression_bytes", 1 << 20),
    ("coefficient_bytes", 16 << 20),
    ("derived_bytes", 32 << 20),
    ("equation_bytes", 32 << 20),
    ("dense_states", 400),
    ("generated_instructions", 500_000),
    ("grid_points", 10_000_000),
    ("stored_values", 400_000_000),
    ("steps", 1_000_000_000),
    ("sweep_runs", 1_000_000),
    ("characteristic_points", 100_000),
    ("family_stages", 100_000),
    ("drawn_edges", 20_000),
    ("report_values", 20_000_000),
    ("repeats", 1_000_000),
    ("threads", 1024),
];

impl Default for Limits {
    fn default() -> Limits {
        let mut limits = Limits {
            file_bytes: 0,
            include_files: 0,
            component_depth: 0,
            instances: 0,
            edges: 0,
            modes: 0,
            expression_depth: 0,
            expression_bytes: 0,
            coefficient_bytes: 0,
            derived_bytes: 0,
            equation_bytes: 0,
            dense_states: 0,
            generated_instructions: 0,
            grid_points: 0,
            stored_values: 0,
            steps: 0,
            sweep_runs: 0,
            characteristic_points: 0,
            family_stages: 0,
            drawn_edges: 0,
            report_values: 0,
            repeats: 0,
            threads: 0,
        };
        for (name, value) in NAMES {
            limits
                .set_named(name, value)
                .expect("every name is a field");
        }
        limits
    }
}

/// A limit's name or value that cannot be set.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LimitError {
    #[error("`{0}` is not a limit; the limits are {known}", known = Limits::names().join(", "))]
    Unknown(String),
    #[error("limit `{name}`: `{value}` is not a whole number of at least 1")]
    Value { name: String, value: String },
    #[error("{key}={value}: a limit is a whole number of at least 1")]
    Environment { key: String, value: String },
}

impl Limits {
    /// The names of the limits, in the order of the README's table.
    pub fn names() -> Vec<&'static str> {
        NAMES.iter().map(|(n, _)| *n).collect()
    }

    /// Every limit with its value here.
    pub fn entries(&self) -> Vec<(&'static str, u64)> {
        NAMES
            .iter()
            .map(|(n, _)| (*n, self.named(n).expect("every name is a field")))
            .collect()
    }

    /// The defaults with the environment's `GRAPHSIM_LIMIT_<NAME>` variables applied.
    pub fn from_env() -> Result<Limits, LimitError> {
        let mut limits = Limits::default();
        for (name, _) in NAMES {
            let key = format!("GRAPHSIM_LIMIT_{}", name.to_ascii_uppercase());
            if let Some(value) = std::env::var_os(&key) {
                let value = value.to_string_lossy();
                limits
                    .parse_assignment(&format!("{name}={value}"))
                    .map_err(|_| LimitError::Environment {
                        key,
                        value: value.into_owned(),
                    })?;
            }
        }
        Ok(limits)
    }

    /// Applies `NAME=VALUE` (a limit's name and a whole number of at least 1).
    pub fn parse_assignment(&mut self, text: &str) -> Result<(), LimitError> {
        let (name, value) = text.split_once('=').unwrap_or((text, ""));
        let (name, value) = (name.trim(), value.trim());
        let parsed = value
            .replace('_', "")
            .parse::<u64>()
            .ok()
            .filter(|v| *v >= 1)
            .ok_or_else(|| LimitError::Value {
                name: name.to_owned(),
                value: value.to_owned(),
            })?;
        self.set_named(name, parsed)
    }

    fn field(&mut self, name: &str) -> Option<Field<'_>> {
        Some(match name {
            "file_bytes" => Field::U64(&mut self.file_bytes),
            "include_files" => Field::Usize(&mut self.include_files),
            "component_depth" => Field::Usize(&mut self.component_depth),
            "instances" => Field::U64(&mut self.instances),
            "edges" => Field::Usize(&mut self.edges),
            "modes" => Field::Usize(&mut self.modes),
            "expression_depth" => Field::Usize(&mut self.expression_depth),
            "expression_bytes" => Field::Usize(&mut self.expression_bytes),
            "coefficient_bytes" => Field::Usize(&mut self.coefficient_bytes),
            "derived_bytes" => Field::U64(&mut self.derived_bytes),
            "equation_bytes" => Field::Usize(&mut self.equation_bytes),
            "dense_states" => Field::Usize(&mut self.dense_states),
            "generated_instructions" => Field::Usize(&mut self.generated_instructions),
            "grid_points" => Field::U64(&mut self.grid_points),
            "stored_values" => Field::U64(&mut self.stored_values),
            "steps" => Field::U64(&mut self.steps),
            "sweep_runs" => Field::U64(&mut self.sweep_runs),
            "characteristic_points" => Field::Usize(&mut self.characteristic_points),
            "family_stages" => Field::Usize(&mut self.family_stages),
            "drawn_edges" => Field::Usize(&mut self.drawn_edges),
            "report_values" => Field::U64(&mut self.report_values),
            "repeats" => Field::U64(&mut self.repeats),
            "threads" => Field::Usize(&mut self.threads),
            _ => return None,
        })
    }

    fn set_named(&mut self, name: &str, value: u64) -> Result<(), LimitError> {
        match self.field(name) {
            Some(Field::U64(f)) => *f = value,
            Some(Field::Usize(f)) => *f = usize::try_from(value).unwrap_or(usize::MAX),
            None => return Err(LimitError::Unknown(name.to_owned())),
        }
        Ok(())
    }

    fn named(&self, name: &str) -> Option<u64> {
        let mut copy = *self;
        Some(match copy.field(name)? {
            Field::U64(f) => *f,
            Field::Usize(f) => *f as u64,
        })
    }
}

enum Field<'a> {
    U64(&'a mut u64),
    Usize(&'a mut usize),
}

/// A size over its limit: what was asked, how much, and the limit's name to raise.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{what} is {size}, more than the limit of {limit} (raise it with --limit {name}=N or GRAPHSIM_LIMIT_{upper}=N)",
    upper = .name.to_ascii_uppercase()
)]
pub struct OverLimit {
    pub what: String,
    pub size: u64,
    pub limit: u64,
    pub name: &'static str,
}

impl Limits {
    /// `size` against the limit `name`, or the error saying so.
    pub fn check(
        &self,
        name: &'static str,
        what: impl Into<String>,
        size: u64,
    ) -> Result<(), OverLimit> {
        let limit = self.named(name).expect("a known limit");
        if size <= limit {
            Ok(())
        } else {
            Err(OverLimit {
                what: what.into(),
                size,
                limit,
                name,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_limit_is_named_set_and_checked() {
        let mut limits = Limits::default();
        assert_eq!(limits.modes, 256);
        for name in Limits::names() {
            limits.parse_assignment(&format!("{name}=7")).unwrap();
            assert_eq!(limits.named(name), Some(7), "{name}");
            assert!(limits.check(name, "x", 7).is_ok());
            let over = limits.check(name, "x", 8).unwrap_err();
            assert!(
                over.to_string().contains(&format!("--limit {name}=N")),
                "{over}"
            );
        }
        assert!(limits.parse_assignment("nope=3").is_err());
        assert!(limits.parse_assignment("modes=0").is_err());
        assert!(limits.parse_assignment("modes=many").is_err());
        assert!(limits.parse_assignment("modes=1_000").is_ok());
        assert_eq!(limits.modes, 1000);
    }
}
