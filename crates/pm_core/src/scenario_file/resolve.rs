//! From what a user wrote to the full scenario: its `base` (a built-in or another file) underneath, the
//! controller preset's settings filled in, every key checked and defaulted by the schema, the trajectory
//! checked move by move, the run's length derived.

use super::builtins::{builtin_overrides, controller_preset, trajectory_preset, BUILTIN_NAMES};
use super::config_error::ConfigError;
use super::merge::merge;
use super::normalise::{check_value, normalise_table};
use super::toml_in::read_toml;
use crate::value::{str_repr, Value};
use std::path::{Path, PathBuf};

fn fail<T>(msg: String) -> Result<T, ConfigError> {
    Err(ConfigError::Invalid(msg))
}

/// `data` over the keys of its `base` (a built-in name, or a scenario file relative to `root`, which may
/// have a base of its own; relative to the working folder without `root`), merged as [`merge`] merges;
/// without `base`, `data` itself. `seen` holds the files on the way (a file may not start from itself).
pub fn with_base(
    data: &Value,
    root: Option<&Path>,
    seen: &[PathBuf],
) -> Result<Value, ConfigError> {
    let Some(base) = data.get("base") else {
        return Ok(data.clone());
    };
    let mut rest = data.clone();
    rest.remove("base");
    let Some(name) = base.as_str() else {
        return fail(format!(
            "base: must be a built-in scenario name or a scenario file, got {}",
            base.repr()
        ));
    };
    let mut under = match builtin_overrides(name) {
        Some(b) => b,
        None => {
            let p = match root {
                Some(r) if !Path::new(name).is_absolute() => r.join(name),
                _ => PathBuf::from(name),
            };
            if !p.is_file() {
                return fail(format!(
                    "base: {} is neither a built-in scenario ({}) nor a file",
                    str_repr(name),
                    BUILTIN_NAMES.join(", ")
                ));
            }
            let real = p.canonicalize().unwrap_or_else(|_| p.clone());
            if seen.contains(&real) {
                return fail(format!("base: {} starts from itself", str_repr(name)));
            }
            let label = format!("base: {}", str_repr(name));
            let mut chain = seen.to_vec();
            chain.push(real);
            let mut under = with_base(&read_toml(&p, Some(&label))?, p.parent(), &chain)?;
            if !under.contains("name") {
                let stem = p
                    .file_stem()
                    .map_or(String::new(), |s| s.to_string_lossy().into_owned());
                under.set("name", Value::Str(stem));
            }
            under
        }
    };
    // Either pressure_weights or pressure_bandwidth: the one given here replaces the other below.
    if let (Some(c), Some(uc)) = (rest.get("controller"), under.get_mut("controller")) {
        if c.is_table() && uc.is_table() {
            for (k, other) in [
                ("pressure_weights", "pressure_bandwidth"),
                ("pressure_bandwidth", "pressure_weights"),
            ] {
                if c.contains(k) {
                    uc.remove(other);
                }
            }
        }
    }
    Ok(merge(&under, &rest))
}

/// A `[controller]` table with its preset's settings filled in under the keys given beside it.
pub fn with_preset(c: &Value) -> Result<Value, ConfigError> {
    let mut out = c.clone();
    let preset = out
        .get("preset")
        .cloned()
        .unwrap_or(Value::Str("paper".into()));
    let Some(settings) = preset.as_str().and_then(controller_preset) else {
        return fail(format!(
            "controller.preset: must be one of 'paper', 'tuned', got {}",
            preset.repr()
        ));
    };
    for (k, v) in settings.members() {
        if k == "pressure_bandwidth" && out.contains("pressure_weights") {
            continue;
        }
        if !out.contains(k) {
            out.set(k, v.clone());
        }
    }
    Ok(out)
}

/// The trajectory `{x0, p_mean0, moves}` of a normalised trajectory table (a preset replaced by its
/// moves).
pub fn resolve_trajectory(spec: &Value) -> Value {
    match spec
        .get("preset")
        .and_then(Value::as_str)
        .and_then(trajectory_preset)
    {
        Some(t) => t,
        None => spec.clone(),
    }
}

fn number(m: &Value, k: &str) -> f64 {
    m.get(k).and_then(Value::as_f64).unwrap_or(0.0)
}

/// End time of the last move of a normalised trajectory (0 without moves).
pub fn trajectory_end(spec: &Value) -> f64 {
    let t = resolve_trajectory(spec);
    let moves = match t.get("moves") {
        Some(Value::List(m)) => m.as_slice(),
        _ => &[],
    };
    moves
        .iter()
        .map(|m| number(m, "start") + number(m, "duration"))
        .fold(None, |acc: Option<f64>, e| {
            Some(acc.map_or(e, |a| a.max(e)))
        })
        .unwrap_or(0.0)
}

/// An error naming the move for a move without exactly one target, or overlapping moves of one channel.
pub fn check_moves(spec: &Value, key: &str) -> Result<(), ConfigError> {
    let t = resolve_trajectory(spec);
    let moves = match t.get("moves") {
        Some(Value::List(m)) => m.clone(),
        _ => Vec::new(),
    };
    for (i, m) in moves.iter().enumerate() {
        if m.contains("x") == m.contains("p_mean") {
            return fail(format!(
                "{key}.moves[{i}]: a move takes exactly one target, x or p_mean"
            ));
        }
    }
    let mut order: Vec<usize> = (0..moves.len()).collect();
    order.sort_by(|&a, &b| number(&moves[a], "start").total_cmp(&number(&moves[b], "start")));
    let mut last_end = [f64::NEG_INFINITY; 2];
    for i in order {
        let m = &moves[i];
        let (ch, name) = if m.contains("x") {
            (0, "x")
        } else {
            (1, "p_mean")
        };
        if number(m, "start") < last_end[ch] - 1e-12 {
            return fail(format!(
                "{key}.moves[{i}]: overlaps the previous {name} move"
            ));
        }
        last_end[ch] = number(m, "start") + number(m, "duration");
    }
    Ok(())
}

/// A trajectory table checked key by key by the schema (types, ranges, a known preset, exactly one
/// target per move, no overlap), with defaults filled in; a preset stays `{preset = name}`.
pub fn normalise_trajectory(v: &Value, key: &str) -> Result<Value, ConfigError> {
    if let Some(p) = v.get("preset") {
        if let Some((other, _)) = v.members().iter().find(|(k, _)| k != "preset") {
            return fail(format!(
                "{key}.{other}: a preset trajectory takes no other keys"
            ));
        }
        let p = check_value("trajectory.preset", p, &format!("{key}.preset"))?;
        return Ok(Value::Table(vec![("preset".into(), p)]));
    }
    let out = normalise_table(v, "trajectory", key, &["trajectory.preset"])?;
    check_moves(&out, key)?;
    Ok(out)
}

/// Python's `round(x, 9)` (correctly rounded to nine decimals).
fn round9(x: f64) -> f64 {
    format!("{x:.9}").parse().unwrap_or(x)
}

/// The full scenario tree of `data` (what a user wrote: a TOML document or a dict): base, preset,
/// every key checked and defaulted, the trajectory normalised (a preset kept by name), the duration
/// derived when not given. Rules that relate several keys are checked by [`super::ScenarioFile`].
pub fn normalise_tree(data: &Value, root: Option<&Path>) -> Result<Value, ConfigError> {
    let mut data = if data.is_table() {
        with_base(data, root, &[])?
    } else {
        data.clone()
    };
    if let Some(c) = data.get("controller") {
        if c.contains("pressure_weights") && c.contains("pressure_bandwidth") {
            return fail(
                "controller.pressure_weights: give either pressure_weights or pressure_bandwidth"
                    .into(),
            );
        }
        if c.is_table() {
            let c = with_preset(c)?;
            data.set("controller", c);
        }
    } else if data.is_table() {
        data.set("controller", with_preset(&Value::table())?);
    }
    let mut out = normalise_table(&data, "", "", &["trajectory"])?;
    if let Some(c) = out.get_mut("controller") {
        if c.contains("pressure_weights") {
            c.remove("pressure_bandwidth");
        }
    }
    let paper = Value::Table(vec![("preset".into(), Value::Str("paper".into()))]);
    let trajectory = normalise_trajectory(data.get("trajectory").unwrap_or(&paper), "trajectory")?;
    let end = trajectory_end(&trajectory);
    out.set("trajectory", trajectory);
    if !out.contains("duration") {
        out.set("duration", Value::Float(round9(end + 2.0)));
    }
    Ok(out)
}
