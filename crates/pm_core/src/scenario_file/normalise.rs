//! A scenario table checked key by key against the schema ([`crate::schema`]): unknown keys, types,
//! ranges and choices, with every default filled in; an error names the key as the user wrote it
//! (`plant.valve.time_constant: must be within [0, 1], got -0.001`).

use super::config_error::ConfigError;
use crate::range::Range;
use crate::schema::{self, Default, Key, Kind};
use crate::value::Value;

/// Keys that were replaced, with the key to use instead.
pub const RENAMED: [(&str, &str); 1] = [("controller.model_mass", "controller.model.mass")];

/// Keys without a default that may be left out (derived, alternatives, or one of a pair).
const OPTIONAL: [&str; 12] = [
    "base",
    "controller.learning.bounds.f_odd",
    "controller.learning.bounds.coulomb",
    "controller.learning.bounds.static_excess",
    "controller.learning.bounds.viscous",
    "controller.learning.bounds.mass",
    "controller.learning.bounds.hysteresis",
    "duration",
    "faults[].channel",
    "controller.pressure_weights",
    "trajectory.moves[].x",
    "trajectory.moves[].p_mean",
];

fn fail<T>(msg: String) -> Result<T, ConfigError> {
    Err(ConfigError::Invalid(msg))
}

fn parent(path: &str) -> &str {
    path.rsplit_once('.').map_or("", |(p, _)| p)
}

fn name(path: &str) -> &str {
    path.rsplit_once('.').map_or(path, |(_, n)| n)
}

/// The member keys of the table at `path` (`""`: the top level), in the schema's order.
pub fn children(path: &str) -> impl Iterator<Item = &'static Key> + '_ {
    schema::keys().filter(move |k| parent(k.path) == path)
}

fn schema_key(path: &str) -> Result<&'static Key, ConfigError> {
    schema::key(path).ok_or_else(|| ConfigError::Invalid(format!("{path}: no such key")))
}

/// A key's default as a value (None: no default, or a table).
pub fn default_value(d: Default) -> Option<Value> {
    Some(match d {
        Default::None | Default::Table => return None,
        Default::Float(x) => Value::Float(x),
        Default::Int(i) => Value::Int(i),
        Default::Bool(b) => Value::Bool(b),
        Default::Str(s) => Value::Str(s.to_string()),
        Default::Floats(v) => Value::List(v.iter().map(|&x| Value::Float(x)).collect()),
        Default::Ints(v) => Value::List(v.iter().map(|&i| Value::Int(i)).collect()),
        Default::EmptyList => Value::List(Vec::new()),
    })
}

/// The table at `path` with every member that has a default (tables filled in recursively).
pub fn defaults(path: &str) -> Value {
    let mut out = Value::table();
    for k in children(path) {
        if let Some(v) = default_value(k.default) {
            out.set(name(k.path), v);
        } else if k.kind == Kind::Table && !OPTIONAL.contains(&k.path) {
            out.set(name(k.path), defaults(k.path));
        }
    }
    out
}

fn in_range(x: f64, r: Option<&Range>) -> bool {
    r.is_none_or(|r| {
        (if r.lo_inclusive { x >= r.lo } else { x > r.lo })
            && (if r.hi_inclusive { x <= r.hi } else { x < r.hi })
    })
}

fn number(v: &Value, shown: &str, r: Option<&Range>) -> Result<Value, ConfigError> {
    let Some(f) = v.as_f64() else {
        return fail(format!(
            "{shown}: must be a number, got {} {}",
            v.type_name(),
            v.repr()
        ));
    };
    if !f.is_finite() {
        return fail(format!("{shown}: must be finite, got {}", v.repr()));
    }
    if !in_range(f, r) {
        let r = r.map(Range::text).unwrap_or_default();
        return fail(format!("{shown}: must be within {r}, got {}", v.repr()));
    }
    Ok(Value::Float(f))
}

fn integer(v: &Value, shown: &str, r: Option<&Range>) -> Result<Value, ConfigError> {
    let Value::Int(i) = v else {
        return fail(format!(
            "{shown}: must be an integer, got {} {}",
            v.type_name(),
            v.repr()
        ));
    };
    if !in_range(*i as f64, r) {
        let r = r.map(Range::text).unwrap_or_default();
        return fail(format!("{shown}: must be within {r}, got {i}"));
    }
    Ok(Value::Int(*i))
}

fn choices_text(choices: &[&str]) -> String {
    let quoted: Vec<String> = choices.iter().map(|c| crate::value::str_repr(c)).collect();
    quoted.join(", ")
}

fn choice(v: &Value, shown: &str, choices: &[&str]) -> Result<Value, ConfigError> {
    match v.as_str() {
        Some(s) if choices.contains(&s) => Ok(v.clone()),
        _ => fail(format!(
            "{shown}: must be one of {}, got {}",
            choices_text(choices),
            v.repr()
        )),
    }
}

fn list<'a>(v: &'a Value, shown: &str) -> Result<&'a [Value], ConfigError> {
    match v {
        Value::List(items) => Ok(items),
        _ => fail(format!("{shown}: must be a list, got {}", v.type_name())),
    }
}

/// `v` checked and normalised as the key at `path` (`shown` names it in errors).
pub fn check_value(path: &str, v: &Value, shown: &str) -> Result<Value, ConfigError> {
    let k = schema_key(path)?;
    let r = k.range();
    match k.kind {
        Kind::Float => number(v, shown, r),
        Kind::Int => integer(v, shown, r),
        Kind::Bool => match v {
            Value::Bool(_) => Ok(v.clone()),
            _ => fail(format!("{shown}: must be true or false, got {}", v.repr())),
        },
        Kind::Str => match v {
            Value::Str(_) => Ok(v.clone()),
            _ => fail(format!("{shown}: must be a string, got {}", v.repr())),
        },
        Kind::Choice(c) => choice(v, shown, c),
        Kind::Floats(n) => {
            let items = list(v, shown)?;
            if items.len() != n {
                return fail(format!(
                    "{shown}: must be a list of {n} numbers, got {}",
                    items.len()
                ));
            }
            let out: Result<Vec<Value>, ConfigError> = items
                .iter()
                .enumerate()
                .map(|(i, x)| number(x, &format!("{shown}[{i}]"), r))
                .collect();
            Ok(Value::List(out?))
        }
        Kind::Ints => {
            let out: Result<Vec<Value>, ConfigError> = list(v, shown)?
                .iter()
                .enumerate()
                .map(|(i, x)| integer(x, &format!("{shown}[{i}]"), r))
                .collect();
            Ok(Value::List(out?))
        }
        Kind::Table => normalise_table(v, path, shown, &[]),
        Kind::PresetOrTable(c) => match v {
            Value::Str(_) => choice(v, shown, c),
            Value::Table(_) => normalise_table(v, path, shown, &[]),
            _ => fail(format!(
                "{shown}: must be one of {} or a table",
                choices_text(c)
            )),
        },
        Kind::BoolOrTable => match v {
            Value::Bool(false) => Ok(Value::Bool(false)),
            Value::Bool(true) => Ok(defaults(path)),
            Value::Table(_) => normalise_table(v, path, shown, &[]),
            _ => fail(format!(
                "{shown}: must be true, false or a table, got {}",
                v.repr()
            )),
        },
        Kind::FalseOrFloat => match v {
            Value::Bool(false) => Ok(Value::Bool(false)),
            Value::Bool(true) => fail(format!("{shown}: give a number (the weight) or false")),
            _ => number(v, shown, r),
        },
        Kind::Tables => {
            let member = format!("{path}[]");
            let out: Result<Vec<Value>, ConfigError> = list(v, shown)?
                .iter()
                .enumerate()
                .map(|(i, x)| normalise_table(x, &member, &format!("{shown}[{i}]"), &[]))
                .collect();
            Ok(Value::List(out?))
        }
    }
}

/// The table at `path` checked key by key (unknown keys, types, ranges, choices) with every default
/// filled in, in the schema's order; the error names the key (`shown` is how the table is named).
/// Members whose paths are in `skip` are left to the caller (accepted, neither checked nor filled in).
pub fn normalise_table(
    v: &Value,
    path: &str,
    shown: &str,
    skip: &[&str],
) -> Result<Value, ConfigError> {
    let Value::Table(given) = v else {
        let what = if shown.is_empty() { "scenario" } else { shown };
        return fail(format!("{what}: must be a table, got {}", v.type_name()));
    };
    let prefix = if shown.is_empty() {
        String::new()
    } else {
        format!("{shown}.")
    };
    for (k, _) in given {
        if !children(path).any(|c| name(c.path) == k) {
            let full = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            if let Some((_, new)) = RENAMED.iter().find(|(old, _)| *old == full) {
                return fail(format!("{prefix}{k}: was replaced by {new}"));
            }
            let known: Vec<&str> = children(path).map(|c| name(c.path)).collect();
            let at = if prefix.is_empty() {
                "scenario."
            } else {
                &prefix
            };
            return fail(format!(
                "{at}{k}: unknown key (known: {})",
                known.join(", ")
            ));
        }
    }
    let mut out = Value::table();
    for k in children(path) {
        if skip.contains(&k.path) {
            continue;
        }
        let n = name(k.path);
        if let Some(x) = v.get(n) {
            out.set(n, check_value(k.path, x, &format!("{prefix}{n}"))?);
        } else if let Some(d) = default_value(k.default) {
            out.set(n, d);
        } else if k.kind == Kind::Table && !OPTIONAL.contains(&k.path) {
            out.set(
                n,
                normalise_table(&Value::table(), k.path, &format!("{prefix}{n}"), &[])?,
            );
        } else if !OPTIONAL.contains(&k.path) {
            return fail(format!("{prefix}{n}: missing"));
        }
    }
    Ok(out)
}
