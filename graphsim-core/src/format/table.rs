//! Scenario inputs given as tables: samples written in the model file, or two columns of a
//! CSV file beside it.

use super::read::Reader;
use crate::Limits;
use crate::model::{InputFunction, InputTable, Interpolation};
use crate::suggest::closest;
use std::path::{Component, Path, PathBuf};
use toml::{Table, Value};

/// What a `table = { ... }` entry says, before any file is read.
struct TableEntry {
    interpolation: Interpolation,
    hold: bool,
    samples: Samples,
}

enum Samples {
    Inline {
        times: Vec<f64>,
        values: Vec<f64>,
    },
    File {
        file: String,
        time: String,
        value: String,
    },
}

impl Reader<'_> {
    /// `file` (a table's, a component's) relative to the model file, refused unless it
    /// stays inside the model's folder; `what` names it in the error.
    pub(super) fn inside_folder(&self, file: &str, what: &str) -> Result<PathBuf, String> {
        let relative = Path::new(file);
        let inside = relative
            .components()
            .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
        if !inside || file.is_empty() {
            return Err(format!(
                "{what} `{file}` must be a path inside the model's folder (no `..`, not absolute)"
            ));
        }
        let folder = self
            .source
            .file
            .parent()
            .unwrap_or(Path::new(""))
            .to_owned();
        let path = folder.join(relative);
        // A link inside the folder may still point out of it.
        if let (Ok(real), Ok(real_folder)) = (path.canonicalize(), folder.canonicalize())
            && !real.starts_with(&real_folder)
        {
            return Err(format!(
                "{what} `{file}` leads outside the model's folder (to {})",
                real.display()
            ));
        }
        Ok(path)
    }

    /// The input function of a `table = { ... }` entry; a CSV file it names is read
    /// (relative to the model file, inside its folder) and becomes the model's samples.
    pub(super) fn table_input(&mut self, body: Value) -> Result<InputFunction, String> {
        let entry = table_entry(body)?;
        let (times, values) = match entry.samples {
            Samples::Inline { times, values } => (times, values),
            Samples::File { file, time, value } => self.csv_columns(&file, &time, &value)?,
        };
        Ok(InputFunction::Table(InputTable::new(
            times,
            values,
            entry.interpolation,
            entry.hold,
        )))
    }

    fn csv_columns(
        &mut self,
        file: &str,
        time: &str,
        value: &str,
    ) -> Result<(Vec<f64>, Vec<f64>), String> {
        let path = self.inside_folder(file, "table file")?;
        let text = (self.reading.resolve)(&path)
            .map_err(|e| format!("cannot read table file {}: {e}", path.display()))?;
        self.included.push(path.clone());
        read_columns(&text, time, value, self.reading.limits)
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}

fn table_entry(body: Value) -> Result<TableEntry, String> {
    let Value::Table(t) = body else {
        return Err("`table` must be a table: { t = [...], value = [...] } or { file = \"...\", time = \"...\", value = \"...\" }".to_owned());
    };
    let file = t.contains_key("file");
    let keys: &[&str] = if file {
        &["file", "time", "value", "interpolation", "extrapolation"]
    } else {
        &["t", "value", "interpolation", "extrapolation"]
    };
    if let Some(k) = t.keys().find(|k| !keys.contains(&k.as_str())) {
        return Err(format!(
            "`table` has an unknown key `{k}` (known here: {})",
            keys.join(", ")
        ));
    }
    let interpolation = match t.get("interpolation") {
        None => Interpolation::default(),
        Some(Value::String(name)) => Interpolation::named(name).ok_or_else(|| {
            format!("`table.interpolation` is `{name}`; it may be `linear` or `previous`")
        })?,
        Some(_) => return Err("`table.interpolation` must be `linear` or `previous`".to_owned()),
    };
    let hold = match t.get("extrapolation") {
        None => false,
        Some(Value::String(name)) if name == "hold" => true,
        Some(Value::String(name)) if name == "error" => false,
        Some(_) => return Err("`table.extrapolation` must be `hold` or `error`".to_owned()),
    };
    let samples = if file {
        Samples::File {
            file: text_field(&t, "file")?,
            time: text_field(&t, "time")?,
            value: text_field(&t, "value")?,
        }
    } else {
        Samples::Inline {
            times: numbers_field(&t, "t")?,
            values: numbers_field(&t, "value")?,
        }
    };
    Ok(TableEntry {
        interpolation,
        hold,
        samples,
    })
}

fn text_field(t: &Table, key: &str) -> Result<String, String> {
    match t.get(key) {
        Some(Value::String(s)) => Ok(s.clone()),
        Some(_) => Err(format!("`table.{key}` must be a string")),
        None => Err(format!("a table from a file needs `{key}`")),
    }
}

fn numbers_field(t: &Table, key: &str) -> Result<Vec<f64>, String> {
    let Some(Value::Array(items)) = t.get(key) else {
        return Err(format!("`table.{key}` must be an array of numbers"));
    };
    items
        .iter()
        .enumerate()
        .map(|(k, v)| match v {
            Value::Float(x) => Ok(*x),
            Value::Integer(i) => Ok(*i as f64),
            _ => Err(format!("`table.{key}`: item {} is not a number", k + 1)),
        })
        .collect()
}

/// Columns `time` and `value` of a CSV text whose first line names the columns; blank
/// lines and lines starting with `#` are skipped.
/// An input's table from a CSV file named outside a model (a command's `--input
/// NAME=FILE.csv`): its `t` column and the column named `input`, linear between the rows
/// and held at the ends, as a scenario's table of that file would be read. The error says
/// what is wrong and where in the file.
pub fn table_file(path: &Path, input: &str, limits: &Limits) -> Result<InputTable, String> {
    let bytes = super::read_bounded(path, limits)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let text =
        String::from_utf8(bytes).map_err(|_| format!("{} is not UTF-8 text", path.display()))?;
    let (times, values) =
        read_columns(&text, "t", input, limits).map_err(|e| format!("{}: {e}", path.display()))?;
    let table = InputTable::new(times, values, Interpolation::Linear, true);
    match table.problem(limits) {
        Some(problem) => Err(format!("{}: {problem}", path.display())),
        None => Ok(table),
    }
}

fn read_columns(
    text: &str,
    time: &str,
    value: &str,
    limits: &Limits,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err("the file has no header line naming its columns".to_owned());
    };
    let names: Vec<&str> = header
        .split(',')
        .map(|n| n.trim().trim_matches('"'))
        .collect();
    let column = |wanted: &str| {
        names.iter().position(|n| *n == wanted).ok_or_else(|| {
            let hint = closest(wanted, names.iter().copied())
                .map(|c| format!("; did you mean `{c}`?"))
                .unwrap_or_default();
            format!(
                "no column `{wanted}` (its columns: {}){hint}",
                names.join(", ")
            )
        })
    };
    let (at_time, at_value) = (column(time)?, column(value)?);
    let limit = limits.grid_points;
    let mut times = Vec::new();
    let mut values = Vec::new();
    for (index, line) in lines {
        if times.len() as u64 >= limit {
            return Err(format!(
                "more than {limit} rows (the grid_points limit; raise it with --limit grid_points=N)"
            ));
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let number = |k: usize, name: &str| -> Result<f64, String> {
            let field = fields.get(k).ok_or_else(|| {
                format!(
                    "line {}: has {} fields, no `{name}`",
                    index + 1,
                    fields.len()
                )
            })?;
            field.parse::<f64>().map_err(|_| {
                format!(
                    "line {}: `{field}` in column `{name}` is not a number",
                    index + 1
                )
            })
        };
        times.push(number(at_time, time)?);
        values.push(number(at_value, value)?);
    }
    Ok((times, values))
}

#[cfg(test)]
mod tests {
    use super::read_columns;
    use crate::Limits;

    #[test]
    fn reads_two_named_columns_skipping_comments() {
        let text = "# a trace\nt, rpm, throttle\n0, 800, 0\n\n0.5, 900, 0.25\n1.0,1000,1\n";
        let (t, v) = read_columns(text, "t", "throttle", &Limits::default()).unwrap_or_default();
        assert_eq!(t, [0.0, 0.5, 1.0]);
        assert_eq!(v, [0.0, 0.25, 1.0]);
    }

    #[test]
    fn names_what_is_wrong_and_where() {
        let text = "t,throttle\n0,0\n0.5,x\n";
        let err = read_columns(text, "t", "throttle", &Limits::default()).unwrap_err();
        assert!(
            err.contains("line 3: `x` in column `throttle` is not a number"),
            "{err}"
        );
        let err = read_columns(text, "t", "throtle", &Limits::default()).unwrap_err();
        assert!(
            err.contains("no column `throtle`") && err.contains("did you mean `throttle`"),
            "{err}"
        );
        let err = read_columns("t,throttle\n0\n", "t", "throttle", &Limits::default()).unwrap_err();
        assert!(err.contains("line 2: has 1 fields"), "{err}");
        assert!(
            read_columns("", "t", "v", &Limits::default())
                .unwrap_err()
                .contains("no header")
        );
    }
}
