//! Writing a scenario tree as TOML text (a recording's scenario, which `pm-axis simulate` runs again):
//! numbers in the shortest notation that reads back as the same value, keys in the tree's order (a
//! table's plain keys before its sub-tables, as TOML needs).

use crate::value::Value;

fn to_toml(v: &Value) -> Option<toml::Value> {
    Some(match v {
        Value::Bool(b) => toml::Value::Boolean(*b),
        Value::Int(i) => toml::Value::Integer(*i),
        Value::Float(x) => toml::Value::Float(*x),
        Value::Str(s) => toml::Value::String(s.clone()),
        Value::List(items) => toml::Value::Array(items.iter().filter_map(to_toml).collect()),
        Value::Table(members) => toml::Value::Table(
            members
                .iter()
                .filter_map(|(k, v)| Some((k.clone(), to_toml(v)?)))
                .collect(),
        ),
        // A value TOML cannot hold (none is left in a normalised scenario).
        Value::Other { .. } => return None,
    })
}

/// The table `tree` as a TOML document (empty for a tree that is not a table).
pub fn toml_text(tree: &Value) -> String {
    match to_toml(tree) {
        Some(toml::Value::Table(t)) => t.to_string(),
        _ => String::new(),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::toml_in::parse_toml;
    use super::*;

    #[test]
    fn awkward_numbers_keep_their_value() {
        let tree = Value::Table(vec![(
            "x".into(),
            Value::List(vec![
                Value::Float(0.1),
                Value::Float(1e-5),
                Value::Float(2.7369100000000002e-3),
                Value::Float(-0.0),
                Value::Float(30.0),
            ]),
        )]);
        assert_eq!(parse_toml(&toml_text(&tree), "back").unwrap(), tree);
    }
}
