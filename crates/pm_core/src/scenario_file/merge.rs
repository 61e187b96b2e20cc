//! Merging scenario trees: a file over its base, `Scenario.replace` over a scenario.

use crate::value::Value;

/// Keys whose tables are replaced whole by a merge, never merged key by key.
const REPLACED_WHOLE: [&str; 3] = ["trajectory", "force_map", "volume_map"];

/// `new` over `base`: tables merge key by key at every depth, except the [`REPLACED_WHOLE`] ones and
/// plain values, which `new` replaces.
pub fn merge(base: &Value, new: &Value) -> Value {
    let mut out = base.clone();
    for (k, v) in new.members() {
        let merged = match out.get(k) {
            Some(old)
                if v.is_table() && old.is_table() && !REPLACED_WHOLE.contains(&k.as_str()) =>
            {
                merge(old, v)
            }
            _ => v.clone(),
        };
        out.set(k, merged);
    }
    out
}
