//! A scenario as data before it is resolved: the tree of a TOML document or a Python dict (tables keep
//! their order), and the notation of its values in error messages, which is Python's (`repr`, the type
//! names `str`, `int`, `float`, `bool`, `list`, `dict`), so that a message reads the same whether the
//! scenario came from Python, a TOML file or the C interface.

/// One value of a scenario tree.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `true` / `false`.
    Bool(bool),
    /// A whole number.
    Int(i64),
    /// A number.
    Float(f64),
    /// Text.
    Str(String),
    /// A list.
    List(Vec<Value>),
    /// A table, in the order its keys were given.
    Table(Vec<(String, Value)>),
    /// Anything else a caller handed in (a Python object of another type): its type name and `repr`,
    /// kept for the error message that rejects it.
    Other {
        /// The type's name.
        type_name: String,
        /// Its `repr`.
        repr: String,
    },
}

impl Value {
    /// An empty table.
    pub const fn table() -> Value {
        Value::Table(Vec::new())
    }

    /// The member `key` of a table (None for a missing key or a value that is no table).
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Table(t) => t.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// The member `key` of a table, mutable.
    pub fn get_mut(&mut self, key: &str) -> Option<&mut Value> {
        match self {
            Value::Table(t) => t.iter_mut().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// True if this is a table with member `key`.
    pub fn contains(&self, key: &str) -> bool {
        self.get(key).is_some()
    }

    /// Sets member `key` of a table (replacing it in place, or appending it); nothing for a non-table.
    pub fn set(&mut self, key: &str, v: Value) {
        if let Value::Table(t) = self {
            match t.iter_mut().find(|(k, _)| k == key) {
                Some(slot) => slot.1 = v,
                None => t.push((key.to_string(), v)),
            }
        }
    }

    /// Removes member `key` of a table, returning it.
    pub fn remove(&mut self, key: &str) -> Option<Value> {
        match self {
            Value::Table(t) => {
                let i = t.iter().position(|(k, _)| k == key)?;
                Some(t.remove(i).1)
            }
            _ => None,
        }
    }

    /// The members of a table (empty for anything else).
    pub fn members(&self) -> &[(String, Value)] {
        match self {
            Value::Table(t) => t,
            _ => &[],
        }
    }

    /// True for a table.
    pub fn is_table(&self) -> bool {
        matches!(self, Value::Table(_))
    }

    /// The number of an `Int` or `Float` (not of a `Bool`).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(x) => Some(*x),
            _ => None,
        }
    }

    /// The text of a `Str`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }

    /// Python's name of the value's type.
    pub fn type_name(&self) -> &str {
        match self {
            Value::Bool(_) => "bool",
            Value::Int(_) => "int",
            Value::Float(_) => "float",
            Value::Str(_) => "str",
            Value::List(_) => "list",
            Value::Table(_) => "dict",
            Value::Other { type_name, .. } => type_name,
        }
    }

    /// Python's `repr` of the value, e.g. `'abc'`, `1e-05`, `[1, 2.0]`, `{'a': True}`.
    pub fn repr(&self) -> String {
        match self {
            Value::Bool(b) => (if *b { "True" } else { "False" }).to_string(),
            Value::Int(i) => i.to_string(),
            Value::Float(x) => float_repr(*x),
            Value::Str(s) => str_repr(s),
            Value::List(items) => {
                let inner: Vec<String> = items.iter().map(Value::repr).collect();
                format!("[{}]", inner.join(", "))
            }
            Value::Table(t) => {
                let inner: Vec<String> = t
                    .iter()
                    .map(|(k, v)| format!("{}: {}", str_repr(k), v.repr()))
                    .collect();
                format!("{{{}}}", inner.join(", "))
            }
            Value::Other { repr, .. } => repr.clone(),
        }
    }
}

/// The digits and decimal exponent of `x`'s shortest round-trip form (`x` finite, not zero):
/// `1.25e-5` gives `("125", -5)`.
fn shortest_digits(x: f64) -> (String, i32) {
    let e = format!("{:e}", x.abs());
    let (mantissa, exp) = e.split_once('e').unwrap_or((&e, "0"));
    (mantissa.replace('.', ""), exp.parse().unwrap_or(0))
}

/// `digits` (d.ddd) times 10^`exp` in positional notation.
fn positional(digits: &str, exp: i32) -> String {
    let n = digits.len() as i32;
    if exp < 0 {
        format!("0.{}{digits}", "0".repeat((-exp - 1) as usize))
    } else if exp + 1 >= n {
        format!("{digits}{}", "0".repeat((exp + 1 - n) as usize))
    } else {
        let (a, b) = digits.split_at((exp + 1) as usize);
        format!("{a}.{b}")
    }
}

/// `digits` times 10^`exp` in exponent notation with Python's sign and two-digit exponent.
fn exponential(digits: &str, exp: i32) -> String {
    let (a, b) = digits.split_at(1);
    let mantissa = if b.is_empty() {
        a.to_string()
    } else {
        format!("{a}.{b}")
    };
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{mantissa}e{sign}{:02}", exp.abs())
}

/// Python's `repr` of a float: the shortest round-trip digits, in exponent form below 1e-4 and from
/// 1e16 on (`1e-05`, `0.0001`, `100000.0`, `1e+16`, `nan`, `inf`).
pub fn float_repr(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return (if x > 0.0 { "inf" } else { "-inf" }).into();
    }
    let sign = if x.is_sign_negative() { "-" } else { "" };
    if x == 0.0 {
        return format!("{sign}0.0");
    }
    let (digits, exp) = shortest_digits(x);
    let body = if (-4..16).contains(&exp) {
        let p = positional(&digits, exp);
        if p.contains('.') {
            p
        } else {
            format!("{p}.0")
        }
    } else {
        exponential(&digits, exp)
    };
    format!("{sign}{body}")
}

/// Python's `format(x, ".{precision}g")` (`g_format(1e6, 6)` is `1e+06`, `g_format(0.001, 6)` is
/// `0.001`).
pub fn g_format(x: f64, precision: usize) -> String {
    if !x.is_finite() {
        return float_repr(x);
    }
    let p = precision.max(1);
    let sign = if x.is_sign_negative() { "-" } else { "" };
    if x == 0.0 {
        return format!("{sign}0");
    }
    let e = format!("{:.*e}", p - 1, x.abs());
    let (mantissa, exp) = e.split_once('e').unwrap_or((&e, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let digits = mantissa.replace('.', "");
    let digits = digits.trim_end_matches('0');
    let digits = if digits.is_empty() { "0" } else { digits };
    let body = if exp < -4 || exp >= p as i32 {
        exponential(digits, exp)
    } else {
        positional(digits, exp)
    };
    format!("{sign}{body}")
}

/// Python's `repr` of a string: single quotes (double quotes if it holds a single quote and no double
/// quote), backslash escapes for the quote, backslash and control characters.
pub fn str_repr(s: &str) -> String {
    let quote = if s.contains('\'') && !s.contains('"') {
        '"'
    } else {
        '\''
    };
    let mut out = String::with_capacity(s.len() + 2);
    out.push(quote);
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c == quote => {
                out.push('\\');
                out.push(c);
            }
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                out.push_str(&format!("\\x{:02x}", c as u32));
            }
            c => out.push(c),
        }
    }
    out.push(quote);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_read_as_python_writes_them() {
        let cases = [
            (1e-5, "1e-05"),
            (1e-4, "0.0001"),
            (-0.001, "-0.001"),
            (100000.0, "100000.0"),
            (1e16, "1e+16"),
            (1.5e300, "1.5e+300"),
            (0.1 + 0.2, "0.30000000000000004"),
            (30.0, "30.0"),
            (-0.0, "-0.0"),
            (123.456, "123.456"),
            (f64::NAN, "nan"),
            (f64::NEG_INFINITY, "-inf"),
        ];
        for (x, want) in cases {
            assert_eq!(float_repr(x), want, "{x:e}");
        }
    }

    #[test]
    fn g_is_pythons_g() {
        let cases = [
            (1e6, 6, "1e+06"),
            (1e5, 6, "100000"),
            (0.001, 6, "0.001"),
            (1e-5, 6, "1e-05"),
            (0.5, 6, "0.5"),
            (6.8e5, 6, "680000"),
            (123456.7, 4, "1.235e+05"),
            (999999.5, 6, "1e+06"),
            (0.0, 6, "0"),
            (-2.5, 6, "-2.5"),
            (1.23456789, 4, "1.235"),
        ];
        for (x, p, want) in cases {
            assert_eq!(g_format(x, p), want, "{x:e} .{p}g");
        }
    }

    #[test]
    fn values_repr_as_python() {
        let v = Value::Table(vec![
            (
                "a".into(),
                Value::List(vec![Value::Int(1), Value::Float(2.0)]),
            ),
            ("b".into(), Value::Bool(true)),
            ("c".into(), Value::Str("it's".into())),
        ]);
        assert_eq!(v.repr(), "{'a': [1, 2.0], 'b': True, 'c': \"it's\"}");
        assert_eq!(v.type_name(), "dict");
        assert_eq!(str_repr("a\nb'\"c"), "'a\\nb\\'\"c'");
    }
}
