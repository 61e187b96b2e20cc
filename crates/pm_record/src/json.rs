//! A JSON object written field by field into a reused buffer: numbers in Rust's shortest round-trip
//! notation (so a reader gets the very f64 that was written), null for a non-finite number.

use std::fmt::Write;

/// A value of a message field.
#[derive(Debug, Clone, Copy)]
pub enum Value<'a> {
    /// A number.
    Num(f64),
    /// A whole number.
    Int(u64),
    /// true / false.
    Bool(bool),
    /// A text of plain characters (no quote or backslash), or null.
    Text(Option<&'a str>),
}

/// Writes the object `{names[i]: values[i]}` into `out` (cleared first).
pub fn object(out: &mut String, names: impl Iterator<Item = &'static str>, values: &[Value<'_>]) {
    out.clear();
    out.push('{');
    for (i, (name, v)) in names.zip(values).enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push('"');
        out.push_str(name);
        out.push_str("\":");
        // Writing into a String cannot fail.
        let _ = match *v {
            Value::Num(x) if x.is_finite() => write!(out, "{x:?}"),
            Value::Num(_) | Value::Text(None) => write!(out, "null"),
            Value::Int(n) => write!(out, "{n}"),
            Value::Bool(b) => write!(out, "{b}"),
            Value::Text(Some(s)) => write!(out, "\"{s}\""),
        };
    }
    out.push('}');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_non_finite_is_null() {
        let mut s = String::new();
        let x = 0.1 + 0.2;
        object(
            &mut s,
            ["a", "b", "c", "d"].into_iter(),
            &[
                Value::Num(x),
                Value::Num(f64::NAN),
                Value::Bool(true),
                Value::Text(Some("spike")),
            ],
        );
        assert_eq!(
            s,
            "{\"a\":0.30000000000000004,\"b\":null,\"c\":true,\"d\":\"spike\"}"
        );
        let back: f64 = "0.30000000000000004".parse().unwrap_or_default();
        assert_eq!(back, x);
    }
}
