//! The allowed range of every bounded scenario key, and the checks that read them: the one place a
//! key's range is written. The core's validation ([`check`], [`check_in`], [`check_horizon`]) reads its
//! ranges from here, and so does the scenario schema (`crate::schema`, which documents every key) and
//! through it the Python package and the user reference. The bounds of the work a run may take
//! ([`MAX_HORIZON`], [`MAX_SAMPLES`], ...) live here too.
//!
//! Checks that relate several keys (t_s a whole multiple of Dt, Fbar > 0 on the stroke, lambda Dt < 1,
//! ...) stay in the code that needs them; the schema's doc line of each such key states the rule.

use crate::consts::{P_ATM, P_SUP};
use crate::error::{positive, Error, Result};
pub use crate::range::Range;
use crate::range::{closed, open, open_closed};

/// Longest prediction horizon M (the work of one NMPC iteration grows with M).
pub const MAX_HORIZON: i64 = 200;
/// Longest prediction time T_P = M t_s, s: beyond it the Euler rollout (45) leaves the stroke by far and
/// the cubic force map overflows.
pub const MAX_PREDICTION_TIME: f64 = 1.0;
/// Largest number of Gauss-Newton iterations per NMPC sample (bounded work).
pub const MAX_ITERATIONS: i64 = 100;
/// Largest number of inner samples of one simulation (bounded work).
pub const MAX_SAMPLES: f64 = 1e8;
/// Largest number of recorded samples of one simulation (bounded memory: 15 arrays of f64, about 600 MB).
pub const MAX_RECORDS: f64 = 5e6;

/// The range of one key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Dotted path of the key, e.g. `plant.valve.time_constant`.
    pub path: &'static str,
    /// Allowed numbers (numbers and the numbers of lists).
    pub range: Range,
}

/// The bounded keys of a model section (`plant.` or `controller.model.`): the same ranges in both.
#[rustfmt::skip]
macro_rules! model_bounds {
    ($p:literal) => {
        [
            Bound { path: concat!($p, "volume_map.b0"), range: open_closed(0.0, 10.0) },
            Bound { path: concat!($p, "volume_map.b1"), range: closed(0.0, 1e-5) },
            Bound { path: concat!($p, "mass"), range: open_closed(0.0, 1e4) },
            Bound { path: concat!($p, "supply_pressure"), range: open_closed(P_ATM, 2e6) },
            Bound { path: concat!($p, "polytropic_exponent"), range: closed(1.0, 1.4) },
            Bound { path: concat!($p, "temperature"), range: open(200.0, 400.0) },
            Bound { path: concat!($p, "friction.coulomb"), range: closed(0.0, 1e4) },
            Bound { path: concat!($p, "friction.static"), range: closed(0.0, 1e4) },
            Bound { path: concat!($p, "friction.stribeck_velocity"), range: open_closed(0.0, 10.0) },
            Bound { path: concat!($p, "friction.viscous"), range: closed(0.0, 1e5) },
            Bound { path: concat!($p, "valve.sonic_conductance"), range: open_closed(0.0, 1e-5) },
            Bound { path: concat!($p, "valve.critical_ratio"), range: open(0.0, 0.999) },
            Bound { path: concat!($p, "valve.time_constant"), range: closed(0.0, 1.0) },
        ]
    };
}

/// The unbounded model keys that errors name (the maps' coefficient lists).
macro_rules! model_lists {
    ($p:literal) => {
        [
            concat!($p, "force_map.fbar"),
            concat!($p, "force_map.f"),
            concat!($p, "volume_map.a"),
        ]
    };
}

const PLANT_MODEL: [Bound; 13] = model_bounds!("plant.");
const PLANT_LISTS: [&str; 3] = model_lists!("plant.");
const CONTROLLER_LISTS: [&str; 3] = model_lists!("controller.model.");
const CONTROLLER_MODEL: [Bound; 13] = model_bounds!("controller.model.");

#[rustfmt::skip]
const OTHER: [Bound; 64] = [
    // 1e8 inner samples (MAX_SAMPLES) at the default inner_sample_time of 1 ms: the one rule of `duration`
    Bound { path: "duration", range: open_closed(0.0, 1e5) },
    Bound { path: "record_interval", range: closed(0.0, 3600.0) },
    Bound { path: "plant.integration_step", range: open_closed(0.0, 1e-2) },
    Bound { path: "plant.hysteresis.force", range: closed(0.0, 1e4) },
    Bound { path: "plant.hysteresis.deflection", range: open_closed(0.0, 0.1) },
    Bound { path: "plant.hysteresis.elements", range: closed(1.0, 64.0) },
    Bound { path: "plant.hysteresis.reference_pressure", range: open_closed(0.0, 2e6) },
    Bound { path: "plant.supply_reservoir.volume", range: open_closed(0.0, 1.0) },
    Bound { path: "plant.supply_reservoir.line_conductance", range: open_closed(0.0, 1e-3) },
    Bound { path: "plant.supply_reservoir.polytropic_exponent", range: closed(1.0, 1.4) },
    Bound { path: "sensors.position_noise", range: closed(0.0, 0.01) },
    Bound { path: "sensors.velocity_noise", range: closed(0.0, 1.0) },
    Bound { path: "sensors.pressure_noise", range: closed(0.0, 1e5) },
    Bound { path: "sensors.seed", range: closed(0.0, 9.223372036854775e18) },
    Bound { path: "sensors.position_delay", range: closed(0.0, 0.1) },
    Bound { path: "sensors.pressure_delay", range: closed(0.0, 0.1) },
    Bound { path: "sensors.position_resolution", range: closed(0.0, 1e-3) },
    Bound { path: "sensors.pressure_resolution", range: closed(0.0, 1e5) },
    Bound { path: "sensors.velocity_filter", range: closed(0.0, 0.1) },
    Bound { path: "controller.horizon", range: closed(2.0, MAX_HORIZON as f64) },
    Bound { path: "controller.sample_time", range: open_closed(0.0, 1.0) },
    Bound { path: "controller.inner_sample_time", range: open_closed(0.0, 0.1) },
    Bound { path: "controller.iterations", range: closed(1.0, MAX_ITERATIONS as f64) },
    Bound { path: "controller.mu_relative", range: closed(0.0, 1.0) },
    Bound { path: "controller.pressure_limits", range: closed(P_ATM, P_SUP) },
    Bound { path: "controller.constraint_penalty", range: open_closed(0.0, 1e6) },
    Bound { path: "controller.intermediate_points", range: closed(1.0, MAX_HORIZON as f64) },
    Bound { path: "controller.mean_pressure_weight", range: closed(0.0, 1e6) },
    Bound { path: "controller.lukes_degree", range: closed(1.0, 12.0) },
    Bound { path: "controller.pressure_bandwidth", range: open_closed(0.0, 1e4) },
    Bound { path: "controller.pressure_weights.q", range: open_closed(0.0, 1e30) },
    Bound { path: "controller.pressure_weights.r", range: open_closed(0.0, 1e30) },
    Bound { path: "controller.pressure_law.mean_bandwidth", range: open_closed(0.0, 1e4) },
    Bound { path: "controller.pressure_law.difference_bandwidth", range: open_closed(0.0, 1e4) },
    Bound { path: "controller.observer_bandwidth", range: open_closed(0.0, 1e4) },
    Bound { path: "controller.compute_delay", range: closed(0.0, 0.1) },
    Bound { path: "controller.model.hysteresis.force", range: closed(0.0, 1e4) },
    Bound { path: "controller.model.hysteresis.deflection", range: open_closed(0.0, 0.1) },
    Bound { path: "controller.model.hysteresis.elements", range: closed(1.0, 64.0) },
    Bound { path: "controller.model.hysteresis.reference_pressure", range: open_closed(0.0, 2e6) },
    Bound { path: "controller.learning.forgetting_factor", range: open_closed(0.0, 1.0) },
    Bound { path: "controller.learning.excitation", range: closed(0.0, 10.0) },
    Bound { path: "controller.learning.update_interval", range: open_closed(0.0, 10.0) },
    Bound { path: "controller.learning.filter_time_constant", range: open_closed(0.0, 1.0) },
    Bound { path: "controller.learning.min_information", range: closed(0.0, 1.0) },
    Bound { path: "controller.learning.residual_gate", range: open_closed(0.0, 1e6) },
    Bound { path: "controller.learning.model_rate", range: open_closed(0.0, 100.0) },
    Bound { path: "controller.learning.offset_memory", range: open_closed(0.0, 1e6) },
    Bound { path: "controller.learning.max_tracking_error", range: open_closed(0.0, 0.31) },
    Bound { path: "controller.learning.residual_margin", range: closed(0.0, 100.0) },
    Bound { path: "trajectory.x0", range: closed(0.02, 0.29) },
    Bound { path: "trajectory.p_mean0", range: open(P_ATM, P_SUP) },
    Bound { path: "trajectory.moves[].start", range: closed(0.0, 1e6) },
    Bound { path: "trajectory.moves[].duration", range: open_closed(0.0, 1e6) },
    Bound { path: "trajectory.moves[].x", range: closed(0.02, 0.29) },
    Bound { path: "trajectory.moves[].p_mean", range: open(P_ATM, P_SUP) },
    Bound { path: "supervisor.hold_time", range: open_closed(0.0, 10.0) },
    Bound { path: "supervisor.stop_margin", range: open_closed(0.0, 0.1) },
    Bound { path: "supervisor.max_tracking_error", range: open_closed(0.0, 0.31) },
    Bound { path: "supervisor.deadline", range: open_closed(0.0, 10.0) },
    Bound { path: "supervisor.max_overruns", range: closed(1.0, 1e6) },
    Bound { path: "faults[].start", range: closed(0.0, 1e6) },
    Bound { path: "faults[].end", range: closed(0.0, 1e6) },
    Bound { path: "faults[].value", range: closed(-1e9, 1e9) },
];
/// Every bounded key.
pub fn bounds() -> impl Iterator<Item = &'static Bound> {
    PLANT_MODEL.iter().chain(&CONTROLLER_MODEL).chain(&OTHER)
}

/// The range of the key at `path`, if it is bounded.
pub fn range(path: &str) -> Option<&'static Range> {
    bounds().find(|b| b.path == path).map(|b| &b.range)
}

/// `seconds / period` rounded, after checking `seconds` (positive, named `field`) and the bound of
/// [`MAX_SAMPLES`] (the error says `too_many`).
pub fn sample_count(
    field: &'static str,
    seconds: f64,
    period: f64,
    too_many: &'static str,
) -> Result<u64> {
    let s = positive(field, seconds)?;
    let n = (s / period).round();
    if n > MAX_SAMPLES {
        return Err(Error::invalid(field, too_many, s));
    }
    Ok(n as u64)
}

/// Where a model's keys live: the plant's, or the controller's model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Section {
    /// `[plant]`.
    Plant,
    /// `[controller.model]`.
    ControllerModel,
}

impl Section {
    /// The section's path prefix.
    pub fn prefix(self) -> &'static str {
        match self {
            Section::Plant => "plant.",
            Section::ControllerModel => "controller.model.",
        }
    }

    fn bounds(self) -> &'static [Bound] {
        match self {
            Section::Plant => &PLANT_MODEL,
            Section::ControllerModel => &CONTROLLER_MODEL,
        }
    }

    /// The bound of model key `name` in this section.
    fn bound(self, name: &str) -> Option<&'static Bound> {
        let p = self.prefix();
        self.bounds()
            .iter()
            .find(|b| b.path.len() == p.len() + name.len() && b.path.ends_with(name))
    }

    /// The static path of model key `name` in this section (e.g. `controller.model.mass`); `model`
    /// for a name that is not one.
    pub fn path(self, name: &str) -> &'static str {
        let p = self.prefix();
        let lists = match self {
            Section::Plant => &PLANT_LISTS,
            Section::ControllerModel => &CONTROLLER_LISTS,
        };
        let named = |path: &&str| path.len() == p.len() + name.len() && path.ends_with(name);
        match self.bound(name) {
            Some(b) => b.path,
            None => lists.iter().copied().find(named).unwrap_or("model"),
        }
    }
}

fn check_bound(b: &'static Bound, x: f64) -> Result<f64> {
    if !x.is_finite() {
        return Err(Error::invalid(b.path, "must be finite", x));
    }
    if b.range.contains(x) {
        Ok(x)
    } else {
        Err(Error::out_of_range(b.path, &b.range, x))
    }
}

/// `Ok(x)` if `x` is within the range of the key at `path`, else `InvalidInput` naming it and its range.
pub fn check(path: &'static str, x: f64) -> Result<f64> {
    match bounds().find(|b| b.path == path) {
        Some(b) => check_bound(b, x),
        None => Err(Error::invalid(path, "is not a bounded scenario key", x)),
    }
}

/// [`check`] for model key `name` of `section` (errors name the section's path).
pub fn check_in(section: Section, name: &str, x: f64) -> Result<f64> {
    match section.bound(name) {
        Some(b) => check_bound(b, x),
        None => Err(Error::invalid("model", "unknown model key", x)),
    }
}

/// Checks `controller.horizon` (its range) and the prediction time T_P = M t_s (at most 1 s).
pub fn check_horizon(horizon: usize, sample_time: f64) -> Result<()> {
    check("controller.horizon", horizon as f64)?;
    let tp = horizon as f64 * sample_time;
    if tp > MAX_PREDICTION_TIME * (1.0 + 1e-12) {
        return Err(Error::invalid(
            "controller.horizon",
            "times controller.sample_time (the prediction time T_P) must be at most 1 s",
            tp,
        ));
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_unique() {
        let mut paths: Vec<&str> = bounds().map(|b| b.path).collect();
        let n = paths.len();
        paths.sort_unstable();
        paths.dedup();
        assert_eq!(paths.len(), n, "a bounded key is listed twice");
    }

    #[test]
    fn checks_name_the_key_of_their_section_and_its_range() {
        let e = check_in(Section::ControllerModel, "mass", -1.0).unwrap_err();
        assert!(matches!(
            e,
            Error::InvalidInput {
                field: "controller.model.mass",
                ..
            }
        ));
        assert_eq!(
            e.to_string(),
            "controller.model.mass: must be within (0, 10000] (got -1)"
        );
        assert_eq!(
            Section::Plant.path("valve.sonic_conductance"),
            "plant.valve.sonic_conductance"
        );
        assert_eq!(
            Section::ControllerModel.path("volume_map.a"),
            "controller.model.volume_map.a"
        );
        assert_eq!(Section::Plant.path("nosuch"), "model");
        assert!(check("controller.horizon", 201.0).is_err());
        assert!(check_horizon(1, 5e-3).is_err());
        assert!(check_horizon(2, 5e-3).is_ok());
        assert!(check_horizon(201, 5e-3).is_err());
        assert!(check_horizon(150, 1e-2).is_err());
        assert!(check_horizon(200, 5e-3).is_ok());
    }
}
