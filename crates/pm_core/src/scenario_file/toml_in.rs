//! Reading a scenario file: UTF-8 TOML text into a scenario tree, and a file from disk, with one-line
//! errors that start with the file's label.

use super::config_error::ConfigError;
use crate::value::Value;
use std::path::Path;

fn from_toml(v: toml::Value) -> Value {
    match v {
        toml::Value::String(s) => Value::Str(s),
        toml::Value::Integer(i) => Value::Int(i),
        toml::Value::Float(x) => Value::Float(x),
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(d) => Value::Other {
            type_name: "datetime".into(),
            repr: d.to_string(),
        },
        toml::Value::Array(a) => Value::List(a.into_iter().map(from_toml).collect()),
        toml::Value::Table(t) => {
            Value::Table(t.into_iter().map(|(k, v)| (k, from_toml(v))).collect())
        }
    }
}

/// Line and column (from 1) of byte `offset` of `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The TOML document `text` as a tree; an error starting with `label` if it is not valid TOML.
pub fn parse_toml(text: &str, label: &str) -> Result<Value, ConfigError> {
    match text.parse::<toml::Table>() {
        Ok(t) => Ok(from_toml(toml::Value::Table(t))),
        Err(e) => {
            let what = e.message().trim().replace('\n', "; ");
            let at = e.span().map_or(String::new(), |s| {
                let (l, c) = line_column(text, s.start);
                format!(" (at line {l}, column {c})")
            });
            Err(ConfigError::Invalid(format!(
                "{label}: not valid TOML ({what}{at})"
            )))
        }
    }
}

/// The TOML document in the bytes `raw`; an error starting with `label` if they are not UTF-8 TOML.
pub fn parse_toml_bytes(raw: &[u8], label: &str) -> Result<Value, ConfigError> {
    match std::str::from_utf8(raw) {
        Ok(text) => parse_toml(text, label),
        Err(e) => {
            let at = e.valid_up_to();
            Err(ConfigError::Invalid(format!(
                "{label}: not UTF-8 text (byte 0x{:02x} at offset {at})",
                raw.get(at).copied().unwrap_or(0)
            )))
        }
    }
}

/// The TOML file at `path`; an error naming it (or `label`) if it cannot be read or parsed.
pub fn read_toml(path: &Path, label: Option<&str>) -> Result<Value, ConfigError> {
    let shown = path.display().to_string();
    let label = label.unwrap_or(&shown);
    if path.is_dir() {
        return Err(ConfigError::Invalid(format!(
            "{label}: is a folder, not a TOML file"
        )));
    }
    let raw = std::fs::read(path).map_err(|e| {
        let text = e.to_string();
        let reason = text.split(" (os error").next().unwrap_or(&text);
        ConfigError::Invalid(format!("{label}: cannot read ({reason})"))
    })?;
    parse_toml_bytes(&raw, label)
}
