//! The scenario schema: every key of a scenario as data (dotted path, kind, unit, default, range or
//! choices, one line of doc), for the Python package, which normalises scenario tables by it, and for the
//! user reference (`pm-axis schema --markdown`), which is printed from it. It documents the parameter
//! structs and configurations below it and reads from them: the defaults from the structs' constants
//! (a test checks the literal ones against the structs' `Default`s), the ranges from [`crate::limits`].
//!
//! Checks that relate several keys (t_s a whole multiple of Dt, Fbar > 0 on the stroke, lambda Dt < 1,
//! ...) stay in the code that needs them; the doc line of each such key states the rule.

use crate::consts::{POLYTROPIC_EXPONENT, P_SUP, T0};
use crate::learning::LearningConfig;
use crate::limits::Range;
use crate::params::{
    FrictionParams, HysteresisParams, PlantParams, ReservoirParams, SensorParams, ValveParams,
    VolumeMap,
};

/// What a key holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A number.
    Float,
    /// A whole number.
    Int,
    /// `true` or `false`.
    Bool,
    /// Free text.
    Str,
    /// One of the listed names.
    Choice(&'static [&'static str]),
    /// A list of exactly this many numbers.
    Floats(usize),
    /// A list of whole numbers.
    Ints,
    /// A table whose members are keys of their own.
    Table,
    /// A preset name (one of the listed) or a table whose members are keys of their own.
    PresetOrTable(&'static [&'static str]),
    /// `false`, `true` (the members' defaults) or a table whose members are keys of their own.
    BoolOrTable,
    /// `false` (off) or a number.
    FalseOrFloat,
    /// A list of tables; the members are the keys `path[].name`.
    Tables,
}

impl Kind {
    /// The kind's name in the reference.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::Float => "float",
            Kind::Int => "int",
            Kind::Bool => "bool",
            Kind::Str => "string",
            Kind::Choice(_) => "choice",
            Kind::Floats(_) => "list of floats",
            Kind::Ints => "list of ints",
            Kind::Table => "table",
            Kind::PresetOrTable(_) => "name or table",
            Kind::BoolOrTable => "bool or table",
            Kind::FalseOrFloat => "false or float",
            Kind::Tables => "list of tables",
        }
    }
}

/// A key's default value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Default {
    /// No default: the key is required where its table is given, or derived (the doc says how).
    None,
    /// A number.
    Float(f64),
    /// A whole number.
    Int(i64),
    /// A flag.
    Bool(bool),
    /// A name or text.
    Str(&'static str),
    /// A list of numbers.
    Floats(&'static [f64]),
    /// A list of whole numbers.
    Ints(&'static [i64]),
    /// A table: its members' defaults.
    Table,
    /// An empty list of tables.
    EmptyList,
}

/// One scenario key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// Dotted path, e.g. `plant.valve.time_constant`; members of a list of tables are `list[].name`.
    pub path: &'static str,
    /// What it holds.
    pub kind: Kind,
    /// SI unit (`1` for dimensionless, empty where none applies).
    pub unit: &'static str,
    /// Default.
    pub default: Default,
    /// What it does, one line.
    pub doc: &'static str,
}

impl Key {
    /// Allowed numbers (numbers and the numbers of lists), if bounded ([`crate::limits`]).
    pub fn range(&self) -> Option<&'static Range> {
        crate::limits::range(self.path)
    }
}

const NOMINAL_VALVE: ValveParams = ValveParams::NOMINAL;
const RIG_FRICTION: FrictionParams = FrictionParams::RIG;
const NOMINAL_VOLUME: VolumeMap = VolumeMap::NOMINAL;
const SENSORS: SensorParams = SensorParams::NONE;
const HYST: HysteresisParams = HysteresisParams::DEFAULT;
const RESERVOIR: ReservoirParams = ReservoirParams::DEFAULT;

/// The model keys of one section (`plant.` or `controller.model.`): the same keys, the same meaning.
macro_rules! model_keys {
    ($p:literal, $who:literal, $friction_use:literal) => {
        [
            Key { path: concat!($p, "force_map"), kind: Kind::PresetOrTable(&["datasheet", "martens"]), unit: "", default: Default::Str("datasheet"), doc: concat!("force characteristic (4) of both muscles ", $who, ": a preset or {fbar, f}; Fbar must be > 0 on the stroke") },
            Key { path: concat!($p, "force_map.fbar"), kind: Kind::Floats(4), unit: "m^(2-k)", default: Default::None, doc: "coefficients c0..c3 of Fbar(dl) in F = Fbar(dl) p - f(dl), p absolute" },
            Key { path: concat!($p, "force_map.f"), kind: Kind::Floats(4), unit: "N/m^k", default: Default::None, doc: "coefficients c0..c3 of f(dl)" },
            Key { path: concat!($p, "volume_map"), kind: Kind::PresetOrTable(&["nominal"]), unit: "", default: Default::Str("nominal"), doc: concat!("volume characteristic (2) V = A(dl) (b0 + b1 p) of both muscles ", $who, "; A must be > 0 on the stroke") },
            Key { path: concat!($p, "volume_map.a"), kind: Kind::Floats(4), unit: "m^(3-k)", default: Default::None, doc: "coefficients a0..a3 of the cubic A(dl)" },
            Key { path: concat!($p, "volume_map.b0"), kind: Kind::Float, unit: "1", default: Default::Float(NOMINAL_VOLUME.b0), doc: "constant part of the pressure factor" },
            Key { path: concat!($p, "volume_map.b1"), kind: Kind::Float, unit: "1/Pa", default: Default::Float(NOMINAL_VOLUME.b1), doc: "pressure dependence of the volume" },
            Key { path: concat!($p, "mass"), kind: Kind::Float, unit: "kg", default: Default::Float(30.0), doc: concat!("carriage mass ", $who) },
            Key { path: concat!($p, "supply_pressure"), kind: Kind::Float, unit: "Pa", default: Default::Float(P_SUP), doc: concat!("absolute supply pressure of both valves ", $who) },
            Key { path: concat!($p, "polytropic_exponent"), kind: Kind::Float, unit: "1", default: Default::Float(POLYTROPIC_EXPONENT), doc: "polytropic exponent n of the pressure dynamics (3): 1 isothermal, 1.4 adiabatic" },
            Key { path: concat!($p, "temperature"), kind: Kind::Float, unit: "K", default: Default::Float(T0), doc: "air temperature T0 in the pressure dynamics (3)" },
            Key { path: concat!($p, "friction"), kind: Kind::BoolOrTable, unit: "", default: Default::Bool(false), doc: concat!("guideway friction (5) F_R = d_v v + (F_C + (F_S - F_C) exp(-(v/v_s)^2)) tanh(v/1e-3) ", $who, "; true: the members' defaults", $friction_use) },
            Key { path: concat!($p, "friction.coulomb"), kind: Kind::Float, unit: "N", default: Default::Float(RIG_FRICTION.coulomb), doc: "Coulomb force F_C" },
            Key { path: concat!($p, "friction.static"), kind: Kind::Float, unit: "N", default: Default::Float(RIG_FRICTION.static_force), doc: "static (breakaway) force F_S" },
            Key { path: concat!($p, "friction.stribeck_velocity"), kind: Kind::Float, unit: "m/s", default: Default::Float(RIG_FRICTION.stribeck_velocity), doc: "Stribeck velocity v_s" },
            Key { path: concat!($p, "friction.viscous"), kind: Kind::Float, unit: "N s/m", default: Default::Float(RIG_FRICTION.viscous), doc: "viscous coefficient d_v" },
            Key { path: concat!($p, "valve"), kind: Kind::Table, unit: "", default: Default::Table, doc: concat!("the two ISO 6358 proportional valves ", $who) },
            Key { path: concat!($p, "valve.sonic_conductance"), kind: Kind::Float, unit: "m^3/(s Pa)", default: Default::Float(NOMINAL_VALVE.sonic_conductance), doc: "sonic conductance C at full opening" },
            Key { path: concat!($p, "valve.critical_ratio"), kind: Kind::Float, unit: "1", default: Default::Float(NOMINAL_VALVE.critical_ratio), doc: "critical pressure ratio b" },
            Key { path: concat!($p, "valve.time_constant"), kind: Kind::Float, unit: "s", default: Default::Float(NOMINAL_VALVE.time_constant), doc: concat!("spool lag tau (0: none) ", $who) },
        ]
    };
}

const PLANT_MODEL: [Key; 20] = model_keys!("plant.", "of the simulated plant", "");
const CONTROLLER_MODEL: [Key; 20] = model_keys!(
    "controller.model.",
    "in the controller's model",
    ". Friction feedforward: the flat inputs (47) add the friction of the reference velocity, the NMPC predicts with the friction of the predicted velocity and the observer estimates what remains, smoothed at zero velocity with tanh(v/v_eps) in place of tanh(v/1e-3): v_eps = 0.003 m/s in (47), 0.01 m/s in the NMPC, 0.002 m/s in the observer (docs/effects.md); t_s (d_v + max(F_C, F_S)/0.01 + |F_S - F_C| sqrt(2/e)/v_s)/mass must be below 1"
);

const TOP: [Key; 4] = [
    Key { path: "base", kind: Kind::Str, unit: "", default: Default::None, doc: "start from this built-in scenario (nominal, rig, rig_no_observer, rig_hard, rig_hard_no_observer) or scenario file (a path relative to this file): the other keys of this file override its keys, tables key by key (trajectory, force_map and volume_map whole); e.g. base = \"rig\" with [controller] horizon = 8" },
    Key { path: "name", kind: Kind::Str, unit: "", default: Default::Str("nominal"), doc: "the scenario's name, shown in tables and figures" },
    Key { path: "duration", kind: Kind::Float, unit: "s", default: Default::None, doc: "simulated time; default: end of the last move + 2 s; at most 1e8 inner samples (duration / controller.inner_sample_time: the range is that at the default 1 ms, a shorter inner_sample_time allows less) and 5e6 recorded samples (duration / record_interval)" },
    Key { path: "record_interval", kind: Kind::Float, unit: "s", default: Default::Float(5e-3), doc: "interval of the recorded arrays, a whole multiple of controller.inner_sample_time; 0: no arrays, metrics only" },
];

const PLANT_ONLY: [Key; 11] = [
    Key {
        path: "plant",
        kind: Kind::Table,
        unit: "",
        default: Default::Table,
        doc: "the simulated (truth) plant",
    },
    Key {
        path: "plant.integration_step",
        kind: Kind::Float,
        unit: "s",
        default: Default::Float(PlantParams::NOMINAL.integration_step),
        doc: "longest RK4 step of the plant (the spool lag is exact, and a step ends where a spool passes through 0); a 10x finer step changes no metric of rig by more than 1e-5 relative",
    },
    Key { path: "plant.hysteresis", kind: Kind::BoolOrTable, unit: "", default: Default::Bool(false), doc: "force hysteresis of each muscle over its contraction, a Maxwell-slip model: F = Fbar p - f - F_H, F_H = (p - p_atm)/p_ref sum k_j z_j (docs/effects.md); true: the members' defaults" },
    Key { path: "plant.hysteresis.force", kind: Kind::Float, unit: "N", default: Default::Float(HYST.force), doc: "slip force F_s of all elements together at reference_pressure: half the height of a saturated loop" },
    Key { path: "plant.hysteresis.deflection", kind: Kind::Float, unit: "m", default: Default::Float(HYST.deflection), doc: "contraction delta over which the loop saturates (element j of N breaks away at delta j / N)" },
    Key { path: "plant.hysteresis.elements", kind: Kind::Int, unit: "", default: Default::Int(HYST.elements as i64), doc: "number N of elasto-slide elements" },
    Key { path: "plant.hysteresis.reference_pressure", kind: Kind::Float, unit: "Pa", default: Default::Float(HYST.reference_pressure), doc: "gauge pressure p_ref at which the slip force is `force` (F_H scales with the gauge pressure)" },
    Key { path: "plant.supply_reservoir", kind: Kind::BoolOrTable, unit: "", default: Default::Bool(false), doc: "one supply reservoir per valve, fed through a linear line: dp_R/dt = n_R R T0 / V_R (G (p_sup - p_R) - mdot_valve), polytropic (docs/effects.md); false: constant supply pressure; true: the members' defaults" },
    Key { path: "plant.supply_reservoir.volume", kind: Kind::Float, unit: "m^3", default: Default::Float(RESERVOIR.volume), doc: "volume V_R of each reservoir" },
    Key { path: "plant.supply_reservoir.line_conductance", kind: Kind::Float, unit: "kg/(s Pa)", default: Default::Float(RESERVOIR.line_conductance), doc: "conductance G of the line from the supply; the reservoir recovers with tau_R = V_R / (n_R R T0 G)" },
    Key { path: "plant.supply_reservoir.polytropic_exponent", kind: Kind::Float, unit: "1", default: Default::Float(RESERVOIR.polytropic_exponent), doc: "polytropic exponent n_R of the reservoir's air: 1 isothermal, 1.4 adiabatic" },
];

const SENSOR_KEYS: [Key; 11] = [
    Key {
        path: "sensors",
        kind: Kind::Table,
        unit: "",
        default: Default::Table,
        doc: "measurement noise (Gaussian, seeded)",
    },
    Key {
        path: "sensors.position_noise",
        kind: Kind::Float,
        unit: "m",
        default: Default::Float(SENSORS.position_noise),
        doc: "standard deviation of the position reading",
    },
    Key {
        path: "sensors.velocity_noise",
        kind: Kind::Float,
        unit: "m/s",
        default: Default::Float(SENSORS.velocity_noise),
        doc: "standard deviation of the velocity reading",
    },
    Key {
        path: "sensors.pressure_noise",
        kind: Kind::Float,
        unit: "Pa",
        default: Default::Float(SENSORS.pressure_noise),
        doc: "standard deviation of each pressure reading",
    },
    Key {
        path: "sensors.seed",
        kind: Kind::Int,
        unit: "",
        default: Default::Int(0),
        doc: "seed of the noise: the same seed gives the same run",
    },
    Key { path: "sensors.position_delay", kind: Kind::Float, unit: "s", default: Default::Float(0.0), doc: "delay of the position and velocity readings, any value (linear interpolation on the plant's integration grid)" },
    Key { path: "sensors.pressure_delay", kind: Kind::Float, unit: "s", default: Default::Float(0.0), doc: "delay of both pressure readings, any value (linear interpolation on the plant's integration grid)" },
    Key { path: "sensors.position_resolution", kind: Kind::Float, unit: "m", default: Default::Float(0.0), doc: "encoder resolution: the position reading (noise included) is rounded to a multiple of it; 0: not quantised" },
    Key { path: "sensors.pressure_resolution", kind: Kind::Float, unit: "Pa", default: Default::Float(0.0), doc: "step of the pressure converter: the gauge reading (noise included) is rounded to a multiple of it; 0: not quantised" },
    Key { path: "sensors.velocity", kind: Kind::Choice(&["measured", "encoder"]), unit: "", default: Default::Str("measured"), doc: "velocity reading: measured (true velocity plus velocity_noise) or encoder (backward difference of the quantised position over inner_sample_time, filtered by velocity_filter; velocity_noise unused)" },
    Key { path: "sensors.velocity_filter", kind: Kind::Float, unit: "s", default: Default::Float(0.0), doc: "time constant of the first-order filter of the encoder velocity; 0: none" },
];

const CONTROLLER_KEYS: [Key; 28] = [
    Key { path: "controller", kind: Kind::Table, unit: "", default: Default::Table, doc: "the cascade controller" },
    Key { path: "controller.preset", kind: Kind::Choice(&["paper", "tuned"]), unit: "", default: Default::Str("paper"), doc: "a named set of controller settings: paper (the defaults, the paper's settings) or tuned (found by pm-axis tune: horizon, pressure loops, initialisation, discretisation, observer bandwidth, iterations); controller keys given beside it override it" },
    Key { path: "controller.model", kind: Kind::Table, unit: "", default: Default::Table, doc: "the controller's model of the axis (the same keys as [plant] but integration_step); default: the datasheet model without friction. friction, when given, is the controller's friction feedforward (controller.model.friction); valve.time_constant is accepted so that one model file serves both sections, but the controller does not use it: the inverse valve characteristic is static" },
    Key { path: "controller.horizon", kind: Kind::Int, unit: "", default: Default::Int(15), doc: "prediction horizon M in samples (17); M t_s at most 1 s; M = 1 is refused: its Euler-predicted position does not depend on the inputs, and with heun the closed loop runs into an end stop" },
    Key { path: "controller.sample_time", kind: Kind::Float, unit: "s", default: Default::Float(5e-3), doc: "NMPC sample time t_s, a whole multiple of inner_sample_time" },
    Key { path: "controller.inner_sample_time", kind: Kind::Float, unit: "s", default: Default::Float(1e-3), doc: "sample time Dt of the pressure loops and the observer" },
    Key { path: "controller.discretisation", kind: Kind::Choice(&["euler", "heun"]), unit: "", default: Default::Str("euler"), doc: "discretisation of the NMPC's prediction model (45)" },
    Key { path: "controller.iterations", kind: Kind::Int, unit: "", default: Default::Int(1), doc: "Gauss-Newton iterations (29)-(30) per NMPC sample" },
    Key { path: "controller.mu_relative", kind: Kind::Float, unit: "1", default: Default::Float(1e-9), doc: "regularisation (28): mu = mu_relative trace(J J^T)" },
    Key { path: "controller.armijo", kind: Kind::Bool, unit: "", default: Default::Bool(true), doc: "Armijo step-width control on 1/2 |e|^2" },
    Key { path: "controller.pressure_limits", kind: Kind::Floats(2), unit: "Pa", default: Default::Floats(&[1.2e5, 6.8e5]), doc: "[p_min, p_max] of the desired pressures, p_min < p_max" },
    Key { path: "controller.constraint_penalty", kind: Kind::FalseOrFloat, unit: "1/Pa^2", default: Default::Bool(false), doc: "input-constraint penalty (38)-(39): false or its weight w" },
    Key { path: "controller.intermediate_points", kind: Kind::Ints, unit: "", default: Default::Ints(&[]), doc: "horizon indices of intermediate error points (40), each in 1..M-1, increasing" },
    Key { path: "controller.mean_pressure_weight", kind: Kind::Float, unit: "1/Pa", default: Default::Float(0.0), doc: "weight of an error row on the mean pressure at the horizon end (0: no row)" },
    Key { path: "controller.initialisation", kind: Kind::Choice(&["shift", "inverse_model"]), unit: "", default: Default::Str("shift"), doc: "initial input vector: the shifted last solution (31) or the inverse model (41)-(43)" },
    Key { path: "controller.lukes_degree", kind: Kind::Int, unit: "", default: Default::Int(3), doc: "degree of Lukes' power-series pressure law (7)-(12)" },
    Key { path: "controller.pressure_bandwidth", kind: Kind::Float, unit: "1/s", default: Default::Float(80.0), doc: "bandwidth sigma of the linearised pressure loops (15); replaced by pressure_weights when given" },
    Key { path: "controller.pressure_weights", kind: Kind::Table, unit: "", default: Default::None, doc: "constant weights of the pressure cost (15) instead of pressure_bandwidth" },
    Key { path: "controller.pressure_weights.q", kind: Kind::Float, unit: "1/bar^2", default: Default::None, doc: "state weight q_p (pressure in bar)" },
    Key { path: "controller.pressure_weights.r", kind: Kind::Float, unit: "s^2/m^6", default: Default::None, doc: "input weight r_p (u in m^3/s)" },
    Key { path: "controller.pressure_law", kind: Kind::PresetOrTable(&["scalar"]), unit: "", default: Default::Str("scalar"), doc: "the pressure loops: the paper's two scalar laws, or a table for one coupled H2 law of both loops (multivariable Lukes method in error coordinates, lukes_degree <= 7)" },
    Key { path: "controller.pressure_law.mean_bandwidth", kind: Kind::Float, unit: "1/s", default: Default::Float(80.0), doc: "coupled law: bandwidth of the mean-pressure error" },
    Key { path: "controller.pressure_law.difference_bandwidth", kind: Kind::Float, unit: "1/s", default: Default::Float(80.0), doc: "coupled law: bandwidth of the pressure-difference (force) error" },
    Key { path: "controller.observer", kind: Kind::Bool, unit: "", default: Default::Bool(true), doc: "compensate the disturbance force with the observer's estimate (section 5.2)" },
    Key { path: "controller.observer_bandwidth", kind: Kind::Float, unit: "1/s", default: Default::Float(60.0), doc: "observer pole lambda; lambda inner_sample_time must be below 1" },
    Key { path: "controller.observer_estimate", kind: Kind::Choice(&["after_update", "before_update"]), unit: "", default: Default::Str("after_update"), doc: "Euler form of the observer: a sample uses the estimate after its own update (contains the current measurement) or the one before it" },
    Key { path: "controller.compute_delay", kind: Kind::Float, unit: "s", default: Default::Float(0.0), doc: "computation delay of the rig: valve commands take effect this long after the measurement they were computed from (any value; the controller does not know it)" },
    Key { path: "controller.pressure_reference", kind: Kind::Choice(&["ramp", "hold"]), unit: "", default: Default::Str("ramp"), doc: "desired pressures between NMPC samples: ramp from u_1 toward u_2, or u_1 held" },
];

const LEARN: LearningConfig = LearningConfig::OFF;

const CONTROLLER_EXTRA: [Key; 32] = [
    Key { path: "controller.model.hysteresis", kind: Kind::BoolOrTable, unit: "", default: Default::Bool(false), doc: "hysteresis feedforward: the Maxwell-slip model of plant.hysteresis run on each muscle's measured contraction every inner sample, its force F_H part of the force characteristic of the flat inputs (47), the NMPC (F_H held over the horizon) and the observer (docs/learning.md); true: the members' defaults" },
    Key { path: "controller.model.hysteresis.force", kind: Kind::Float, unit: "N", default: Default::Float(HYST.force), doc: "slip force F_s of all elements together at reference_pressure" },
    Key { path: "controller.model.hysteresis.deflection", kind: Kind::Float, unit: "m", default: Default::Float(HYST.deflection), doc: "contraction delta over which the loop saturates" },
    Key { path: "controller.model.hysteresis.elements", kind: Kind::Int, unit: "", default: Default::Int(HYST.elements as i64), doc: "number N of elasto-slide elements" },
    Key { path: "controller.model.hysteresis.reference_pressure", kind: Kind::Float, unit: "Pa", default: Default::Float(HYST.reference_pressure), doc: "gauge pressure p_ref at which the slip force is `force`" },
    Key { path: "controller.learning", kind: Kind::Table, unit: "", default: Default::Table, doc: "online identification of the carriage equation (5) while the controller runs: recursive least squares on filtered regressors; the flat inputs (47), the NMPC, the observer and the supervisor's prediction use the learned model (docs/learning.md)" },
    Key { path: "controller.learning.enabled", kind: Kind::Bool, unit: "", default: Default::Bool(LEARN.enabled), doc: "learn while running (off: the paper's controller)" },
    Key { path: "controller.learning.force_map", kind: Kind::Bool, unit: "", default: Default::Bool(LEARN.force_map), doc: "learn the force map (4): Fbar at four contractions and the odd part of f about mid-stroke (f's even part cancels in F_l - F_r and stays the model's)" },
    Key { path: "controller.learning.friction", kind: Kind::Bool, unit: "", default: Default::Bool(LEARN.friction), doc: "learn the friction's Coulomb force, static excess F_S - F_C and viscous coefficient (v_s stays the model's, without friction in the model 0.02 m/s); the learned friction is the controller's friction feedforward" },
        Key { path: "controller.learning.hysteresis", kind: Kind::Bool, unit: "", default: Default::Bool(LEARN.hysteresis), doc: "learn the slip force of the muscles' hysteresis (the Maxwell-slip model of controller.model.hysteresis, or without it the plant's default deflection and elements, starting at 0 N); the learned hysteresis is the controller's hysteresis feedforward" },
    Key { path: "controller.learning.offsets", kind: Kind::Bool, unit: "", default: Default::Bool(LEARN.offsets), doc: "learn the difference of the pressure sensors' offsets (a sensor reads p + b); the controller uses the corrected pressures, and an offset is never absorbed into Fbar (a common offset, which (5) cannot tell apart, enters F_l - F_r as an odd cubic that f's odd part carries; docs/learning.md)" },
    Key { path: "controller.learning.calibrate", kind: Kind::Bool, unit: "", default: Default::Bool(LEARN.calibrate), doc: "before the run, with both muscles vented, the pressure sensors' readings less the atmospheric pressure are their offsets, which the controller takes off (simulate averages 0.1 s of readings; on a rig: AxisController.calibrate_pressure_offsets); an offset that appears later is learned (offsets)" },
    Key { path: "controller.learning.mass", kind: Kind::Bool, unit: "", default: Default::Bool(LEARN.mass), doc: "learn the mass; only with force_map = false, since (5) determines only the ratio of the forces to the mass" },
    Key { path: "controller.learning.forgetting_factor", kind: Kind::Float, unit: "1", default: Default::Float(LEARN.forgetting_factor), doc: "RLS forgetting factor per update: the memory is update_interval / (1 - forgetting_factor) of excited motion (50 s at the defaults); 1: none" },
    Key { path: "controller.learning.excitation", kind: Kind::Float, unit: "m/s", default: Default::Float(LEARN.excitation), doc: "least filtered speed |v| at which a sample updates the estimate (no learning, no drift, while the axis holds still)" },
    Key { path: "controller.learning.update_interval", kind: Kind::Float, unit: "s", default: Default::Float(LEARN.update_interval), doc: "interval of the RLS updates and of the learned model's use, a whole multiple of inner_sample_time" },
    Key { path: "controller.learning.filter_time_constant", kind: Kind::Float, unit: "s", default: Default::Float(LEARN.filter_time_constant), doc: "time constant of the first-order filter of the regressors and the velocity (the acceleration is the filtered velocity's derivative)" },
    Key { path: "controller.learning.min_information", kind: Kind::Float, unit: "1", default: Default::Float(LEARN.min_information), doc: "least information phi' P phi of a sample (normalised: the prior's variance is 1 in every direction) that updates the estimate; a sample along directions already known is skipped" },
    Key { path: "controller.learning.residual_gate", kind: Kind::Float, unit: "1", default: Default::Float(LEARN.residual_gate), doc: "a sample whose prediction error exceeds this many of the running standard deviations is refused as an outlier (a lasting change raises the deviation and is learned)" },
    Key { path: "controller.learning.offset_memory", kind: Kind::Float, unit: "s", default: Default::Float(LEARN.offset_memory), doc: "memory of the pressure offset's estimate, s of excited motion (at most the forgetting factor's): an offset that appears or drifts is learned by the offset, not by the force map" },
    Key { path: "controller.learning.model_rate", kind: Kind::Float, unit: "s", default: Default::Float(LEARN.model_rate), doc: "the model in use moves toward the estimate by at most one prior standard deviation of each value in this time (a revert ten times as fast)" },
    Key { path: "controller.learning.max_tracking_error", kind: Kind::Float, unit: "m", default: Default::Float(LEARN.max_tracking_error), doc: "a learned model in use is reverted when the filtered |e_x| (time constant 0.5 s) exceeds this" },
    Key { path: "controller.learning.residual_margin", kind: Kind::Float, unit: "1", default: Default::Float(LEARN.residual_margin), doc: "a learned model in use is reverted when its prediction residual of (5) (high-passed, mean square over 2 s) exceeds the prior model's by more than this fraction" },
    Key { path: "controller.learning.bounds", kind: Kind::Table, unit: "", default: Default::Table, doc: "bounds [lo, hi] of the learned values; each must contain the model's value" },
    Key { path: "controller.learning.bounds.fbar", kind: Kind::Floats(2), unit: "1", default: Default::Floats(&LearningConfig::FBAR_FACTORS), doc: "factors on the model's Fbar at the contractions 0, d/3, 2d/3, d" },
    Key { path: "controller.learning.bounds.f_odd", kind: Kind::Floats(2), unit: "N", default: Default::None, doc: "both coefficients c1, c3 of the learned odd part of f, c1 s + c3 s^3 with s = (2 dl - dl_max)/dl_max; default: +- the largest |f| of the model on the stroke" },
    Key { path: "controller.learning.bounds.coulomb", kind: Kind::Floats(2), unit: "N", default: Default::None, doc: "Coulomb force; default: from 0 to the largest the NMPC's sample time admits (controller.model.friction's rule) with the viscous coefficient at its upper bound" },
        Key { path: "controller.learning.bounds.static_excess", kind: Kind::Floats(2), unit: "N", default: Default::None, doc: "static excess F_S - F_C; default: [0, 10] (or up to twice the model's, if larger)" },
    Key { path: "controller.learning.bounds.viscous", kind: Kind::Floats(2), unit: "N s/m", default: Default::None, doc: "viscous coefficient; default: [0, 200] (or up to the model's, if larger)" },
        Key { path: "controller.learning.bounds.hysteresis", kind: Kind::Floats(2), unit: "N", default: Default::None, doc: "slip force of the hysteresis; default: [0, 200] (or up to twice the model's, if larger)" },
    Key { path: "controller.learning.bounds.mass", kind: Kind::Floats(2), unit: "kg", default: Default::None, doc: "mass; default: a factor 0.5..2 around the model's" },
    Key { path: "controller.learning.bounds.offset", kind: Kind::Floats(2), unit: "Pa", default: Default::Floats(&[-LearningConfig::OFFSET_MAX, LearningConfig::OFFSET_MAX]), doc: "difference b_l - b_r of the pressure sensors' offsets" },
];

const TRAJECTORY_KEYS: [Key; 9] = [
    Key { path: "trajectory", kind: Kind::Table, unit: "", default: Default::Table, doc: "the reference: a preset, or x0, p_mean0 and moves (rest-to-rest polynomial 35s^4 - 84s^5 + 70s^6 - 20s^7); the pressures (47) it needs must stay within controller.pressure_limits" },
    Key { path: "trajectory.preset", kind: Kind::Choice(&["paper"]), unit: "", default: Default::Str("paper"), doc: "a named trajectory (paper: shaped like the paper's Fig. 4, 29.4 s); takes no other keys" },
    Key { path: "trajectory.x0", kind: Kind::Float, unit: "m", default: Default::Float(0.155), doc: "start position" },
    Key { path: "trajectory.p_mean0", kind: Kind::Float, unit: "Pa", default: Default::Float(4e5), doc: "start mean pressure" },
    Key { path: "trajectory.moves", kind: Kind::Tables, unit: "", default: Default::EmptyList, doc: "moves; moves of one channel may not overlap" },
    Key { path: "trajectory.moves[].start", kind: Kind::Float, unit: "s", default: Default::None, doc: "start of the move" },
    Key { path: "trajectory.moves[].duration", kind: Kind::Float, unit: "s", default: Default::None, doc: "duration of the move" },
    Key { path: "trajectory.moves[].x", kind: Kind::Float, unit: "m", default: Default::None, doc: "target position (a move has exactly one of x and p_mean)" },
    Key { path: "trajectory.moves[].p_mean", kind: Kind::Float, unit: "Pa", default: Default::None, doc: "target mean pressure" },
];

const SUPERVISOR_KEYS: [Key; 7] = [
    Key { path: "supervisor", kind: Kind::Table, unit: "", default: Default::Table, doc: "the supervisor around the cascade: fallback ladder, watchdog, safe state (docs/supervisor.md)" },
    Key { path: "supervisor.enabled", kind: Kind::Bool, unit: "", default: Default::Bool(false), doc: "run the supervisor in simulate" },
    Key { path: "supervisor.hold_time", kind: Kind::Float, unit: "s", default: Default::Float(0.1), doc: "longest a faulty measurement channel is replaced by the model's prediction; a fault lasting longer enters the safe state" },
    Key { path: "supervisor.stop_margin", kind: Kind::Float, unit: "m", default: Default::Float(0.01), doc: "a sound position reading this close to an end stop enters the safe state" },
    Key { path: "supervisor.max_tracking_error", kind: Kind::Float, unit: "m", default: Default::Float(0.005), doc: "|e_x| of the measured position above this enters the safe state" },
    Key { path: "supervisor.deadline", kind: Kind::Float, unit: "s", default: Default::Float(1.5e-3), doc: "a step later than this after the previous one is an overrun; at least controller.inner_sample_time" },
    Key { path: "supervisor.max_overruns", kind: Kind::Int, unit: "", default: Default::Int(5), doc: "this many overruns in a row expire the watchdog (safe state, valves closed)" },
];

const FAULT_KEYS: [Key; 6] = [
    Key { path: "faults", kind: Kind::Tables, unit: "", default: Default::EmptyList, doc: "faults injected into the simulation, each acting only in start <= t < end (docs/supervisor.md)" },
    Key { path: "faults[].kind", kind: Kind::Choice(&["sensor_dropout", "sensor_stuck", "sensor_spike", "sensor_bias", "sensor_delay", "supply_drop", "valve_stuck", "leak", "payload", "overrun", "nmpc_failure"]), unit: "", default: Default::None, doc: "what the fault does: a sensor reads NaN, holds, jumps once by value, reads value off, lags by value s; the supply falls to value Pa; a spool holds at opening value; a leak of conductance value m^3/(s Pa); the mass steps by value kg; each controller step is delayed by value s; the NMPC is handed a NaN disturbance input and fails" },
    Key { path: "faults[].channel", kind: Kind::Choice(&["x", "v", "p_l", "p_r", "l", "r"]), unit: "", default: Default::None, doc: "x, v, p_l, p_r for sensor faults; l, r for valve_stuck and leak; none for the others" },
    Key { path: "faults[].start", kind: Kind::Float, unit: "s", default: Default::None, doc: "start of the fault (a spike acts on the first reading at or after it)" },
    Key { path: "faults[].end", kind: Kind::Float, unit: "s", default: Default::None, doc: "end of the fault (exclusive), >= start" },
    Key { path: "faults[].value", kind: Kind::Float, unit: "", default: Default::Float(0.0), doc: "the magnitude, in the unit of the kind (unused by sensor_dropout, sensor_stuck and nmpc_failure)" },
];

const SECTIONS: [&[Key]; 10] = [
    &TOP,
    &PLANT_ONLY,
    &PLANT_MODEL,
    &SENSOR_KEYS,
    &CONTROLLER_KEYS,
    &CONTROLLER_MODEL,
    &CONTROLLER_EXTRA,
    &TRAJECTORY_KEYS,
    &SUPERVISOR_KEYS,
    &FAULT_KEYS,
];

/// Every key, section by section.
pub fn keys() -> impl Iterator<Item = &'static Key> {
    SECTIONS.iter().flat_map(|s| s.iter())
}

/// The key at `path`, if there is one.
pub fn key(path: &str) -> Option<&'static Key> {
    keys().find(|k| k.path == path)
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::cascade::CascadeConfig;

    #[test]
    fn paths_are_unique_and_members_have_parents() {
        let all: Vec<&Key> = keys().collect();
        for (i, k) in all.iter().enumerate() {
            assert!(
                all[i + 1..].iter().all(|o| o.path != k.path),
                "{} twice",
                k.path
            );
            if let Some((parent, _)) = k.path.rsplit_once('.') {
                let parent = parent.trim_end_matches("[]");
                assert!(key(parent).is_some(), "{} has no parent {parent}", k.path);
            }
        }
    }

    #[test]
    fn defaults_are_inside_their_ranges() {
        for k in keys() {
            if let (Default::Float(x), Some(r)) = (k.default, k.range()) {
                assert!(r.contains(x), "{} default {x} outside {}", k.path, r.text());
            }
        }
    }

    #[test]
    fn schema_defaults_are_the_cores_defaults() {
        let c = CascadeConfig::default();
        let f = |p: &str| match key(p).unwrap().default {
            Default::Float(x) => x,
            Default::Int(i) => i as f64,
            other => panic!("{p}: {other:?}"),
        };
        assert_eq!(f("controller.horizon"), c.nmpc.horizon as f64);
        assert_eq!(f("controller.sample_time"), c.nmpc.sample_time);
        assert_eq!(f("controller.inner_sample_time"), c.inner_sample_time);
        assert_eq!(f("controller.mu_relative"), c.nmpc.mu_relative);
        assert_eq!(f("controller.observer_bandwidth"), c.observer_bandwidth);
        assert_eq!(f("controller.iterations"), c.nmpc.iterations as f64);
        assert_eq!(f("controller.lukes_degree"), c.pressure.lukes_degree as f64);
        assert_eq!(f("controller.model.mass"), c.model.axis.mass);
    }

    #[test]
    fn every_bounded_key_is_a_numeric_schema_key() {
        for b in crate::limits::bounds() {
            let k =
                key(b.path).unwrap_or_else(|| panic!("{} is bounded but no schema key", b.path));
            assert!(
                matches!(
                    k.kind,
                    Kind::Float | Kind::Int | Kind::Floats(_) | Kind::Ints | Kind::FalseOrFloat
                ),
                "{} is bounded but holds {}",
                b.path,
                k.kind.name()
            );
        }
    }
}
