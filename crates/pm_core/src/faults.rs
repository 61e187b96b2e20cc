//! Faults injected into a simulation (the scenario list `[[faults]]`): each acts only inside its time
//! window `start <= t < end`, on top of the plant and sensor models. Sensor faults change the measurement
//! `(x_S, v_S, p_l, p_r)` the controller reads; plant faults change the truth plant (the supply of both
//! valves (ISO 6358), a leak to atmosphere, the carriage mass in (5), a stuck spool); `overrun` delays
//! the controller's step; `nmpc_failure` hands the NMPC a non-finite input, which it refuses (the
//! supervisor's level-1 fallback, [`crate::cascade::AxisController::set_nmpc_fault`]). Everything is deterministic and the injector allocates only when it is built.

use crate::consts::P_ATM;
use crate::error::{Error, Result};
use crate::params::{PlantParams, ValveParams};
use crate::valve::Valve;

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The channel reads NaN.
    SensorDropout,
    /// The channel holds the value it read at the fault's start.
    SensorStuck,
    /// One reading (the first at or after `start`) jumps by `value`.
    SensorSpike,
    /// The channel reads `value` off.
    SensorBias,
    /// The channel lags by `value` s.
    SensorDelay,
    /// The supply of both valves falls to `value` Pa (absolute).
    SupplyDrop,
    /// The spool of one valve holds at opening `value`.
    ValveStuck,
    /// A sonic conductance `value` m^3/(s Pa) from one muscle to atmosphere.
    Leak,
    /// The carriage mass steps by `value` kg.
    Payload,
    /// Each controller step is delayed by `value` s.
    Overrun,
    /// The NMPC is handed a non-finite disturbance input and refuses it (as a corrupted input or a failed
    /// solve would make it fail); the rest of the cascade is untouched.
    NmpcFailure,
}

impl FaultKind {
    /// Every kind, in the order of the reference.
    pub const ALL: [FaultKind; 11] = [
        FaultKind::SensorDropout,
        FaultKind::SensorStuck,
        FaultKind::SensorSpike,
        FaultKind::SensorBias,
        FaultKind::SensorDelay,
        FaultKind::SupplyDrop,
        FaultKind::ValveStuck,
        FaultKind::Leak,
        FaultKind::Payload,
        FaultKind::Overrun,
        FaultKind::NmpcFailure,
    ];

    /// The scenario name.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::SensorDropout => "sensor_dropout",
            FaultKind::SensorStuck => "sensor_stuck",
            FaultKind::SensorSpike => "sensor_spike",
            FaultKind::SensorBias => "sensor_bias",
            FaultKind::SensorDelay => "sensor_delay",
            FaultKind::SupplyDrop => "supply_drop",
            FaultKind::ValveStuck => "valve_stuck",
            FaultKind::Leak => "leak",
            FaultKind::Payload => "payload",
            FaultKind::Overrun => "overrun",
            FaultKind::NmpcFailure => "nmpc_failure",
        }
    }

    /// From the scenario name.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| Error::invalid("faults[].kind", "is not a fault kind", f64::NAN))
    }

    /// True for the kinds that act on a sensor channel (`x`, `v`, `p_l`, `p_r`).
    pub fn on_sensor(self) -> bool {
        matches!(
            self,
            FaultKind::SensorDropout
                | FaultKind::SensorStuck
                | FaultKind::SensorSpike
                | FaultKind::SensorBias
                | FaultKind::SensorDelay
        )
    }

    /// True for the kinds that act on one side (`l`, `r`).
    pub fn on_side(self) -> bool {
        matches!(self, FaultKind::ValveStuck | FaultKind::Leak)
    }
}

/// The sensor channels by name (index into the measurement).
pub const SENSOR_CHANNELS: [&str; 4] = ["x", "v", "p_l", "p_r"];
/// The sides by name (left, right muscle and valve).
pub const SIDE_CHANNELS: [&str; 2] = ["l", "r"];

/// Longest sensor delay, s (the delay line is allocated when the injector is built).
pub const MAX_DELAY: f64 = 1.0;

/// One fault of `[[faults]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// What it does.
    pub kind: FaultKind,
    /// The measurement index (sensor kinds) or side 0 = left, 1 = right (valve_stuck, leak); 0 otherwise.
    pub channel: usize,
    /// Start of the window, s.
    pub start: f64,
    /// End of the window, s (exclusive).
    pub end: f64,
    /// The magnitude (its unit depends on the kind).
    pub value: f64,
}

impl Fault {
    /// A fault from its scenario fields, checked: the channel must fit the kind, `end >= start`, and the
    /// value must be within the kind's range. Errors name `faults[].<field>`.
    pub fn new(
        kind: &str,
        channel: Option<&str>,
        start: f64,
        end: f64,
        value: f64,
    ) -> Result<Self> {
        let kind = FaultKind::from_name(kind)?;
        let channel = if kind.on_sensor() {
            position(&SENSOR_CHANNELS, channel).ok_or_else(|| {
                Error::invalid(
                    "faults[].channel",
                    "a sensor fault needs channel x, v, p_l or p_r",
                    f64::NAN,
                )
            })?
        } else if kind.on_side() {
            position(&SIDE_CHANNELS, channel).ok_or_else(|| {
                Error::invalid(
                    "faults[].channel",
                    "valve_stuck and leak need channel l or r",
                    f64::NAN,
                )
            })?
        } else {
            if channel.is_some() {
                return Err(Error::invalid(
                    "faults[].channel",
                    "supply_drop, payload, overrun and nmpc_failure take no channel",
                    f64::NAN,
                ));
            }
            0
        };
        let start = crate::limits::check("faults[].start", start)?;
        let end = crate::limits::check("faults[].end", end)?;
        if end < start {
            return Err(Error::invalid("faults[].end", "must be >= start", end));
        }
        crate::limits::check("faults[].value", value)?;
        let ok = match kind {
            FaultKind::SensorDropout | FaultKind::SensorStuck | FaultKind::NmpcFailure => true,
            FaultKind::SensorSpike | FaultKind::SensorBias => true,
            FaultKind::SensorDelay => value > 0.0 && value <= MAX_DELAY,
            FaultKind::SupplyDrop => value > P_ATM && value <= 2e6,
            FaultKind::ValveStuck => (-1.0..=1.0).contains(&value),
            FaultKind::Leak => value > 0.0 && value <= 1e-6,
            FaultKind::Payload => value.abs() <= 1e4,
            FaultKind::Overrun => value > 0.0 && value <= 10.0,
        };
        if !ok {
            return Err(Error::invalid(
                "faults[].value",
                "is outside the range of its kind (sensor_delay (0, 1] s, supply_drop (1e5, 2e6] Pa, \
                 valve_stuck [-1, 1], leak (0, 1e-6] m^3/(s Pa), payload [-1e4, 1e4] kg, overrun (0, 10] s)",
                value,
            ));
        }
        Ok(Fault {
            kind,
            channel,
            start,
            end,
            value,
        })
    }

    /// True inside the window.
    #[inline]
    pub fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }
}

fn position(names: &[&str], channel: Option<&str>) -> Option<usize> {
    channel.and_then(|c| names.iter().position(|n| *n == c))
}

/// Changes of the truth plant while faults act (see [`crate::plant::Plant::set_fault_effects`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultEffects {
    /// The valves with the supply of a `supply_drop` (None: the plant's own).
    pub valve: Option<Valve>,
    /// Leak paths to atmosphere of the left and right muscle (None: none).
    pub leak: [Option<Valve>; 2],
    /// Extra carriage mass, kg.
    pub extra_mass: f64,
}

impl FaultEffects {
    /// No change.
    pub const NONE: FaultEffects = FaultEffects {
        valve: None,
        leak: [None, None],
        extra_mass: 0.0,
    };

    /// True if nothing changes.
    pub fn is_none(&self) -> bool {
        *self == Self::NONE
    }
}

/// Applies a list of faults during a simulation: call [`FaultInjector::measure`] once per inner sample,
/// in order, with the clean measurement.
#[derive(Debug, Clone)]
pub struct FaultInjector {
    faults: Vec<Fault>,
    held: Vec<Option<f64>>,
    spiked: Vec<bool>,
    history: Vec<[f64; 4]>,
    head: usize,
    dt: f64,
    plant: PlantParams,
}

impl FaultInjector {
    /// An injector for `faults` on the inner grid `dt` and the truth plant `plant`.
    pub fn new(faults: &[Fault], dt: f64, plant: PlantParams) -> Result<Self> {
        let dt = crate::error::positive("controller.inner_sample_time", dt)?;
        let payload: f64 = faults
            .iter()
            .filter(|f| f.kind == FaultKind::Payload && f.value < 0.0)
            .map(|f| f.value)
            .sum();
        if plant.axis.mass + payload <= 0.0 {
            return Err(Error::invalid(
                "faults[].value",
                "a payload fault would leave no carriage mass",
                payload,
            ));
        }
        let lag = faults
            .iter()
            .filter(|f| f.kind == FaultKind::SensorDelay)
            .map(|f| (f.value / dt).round() as usize)
            .max()
            .unwrap_or(0);
        Ok(FaultInjector {
            held: vec![None; faults.len()],
            spiked: vec![false; faults.len()],
            history: vec![[f64::NAN; 4]; lag + 1],
            faults: faults.to_vec(),
            head: 0,
            dt,
            plant,
        })
    }

    /// True if there are no faults.
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// What the sensor faults in force at `t` do to a reading `y` that is not part of the run (a
    /// calibration before it): biases added, a dropped-out channel NaN; nothing else (no history).
    pub fn static_effects(&self, t: f64, y: [f64; 4]) -> [f64; 4] {
        let mut out = y;
        for f in self.faults.iter().filter(|f| f.active(t)) {
            match f.kind {
                FaultKind::SensorBias => out[f.channel] += f.value,
                FaultKind::SensorDropout => out[f.channel] = f64::NAN,
                _ => {}
            }
        }
        out
    }

    /// The faults.
    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    /// The measurement the controller reads at time `t`, from the clean (noisy) measurement `y`.
    pub fn measure(&mut self, t: f64, y: [f64; 4]) -> [f64; 4] {
        let n = self.history.len();
        self.head = (self.head + 1) % n;
        self.history[self.head] = y;
        let mut out = y;
        for (i, f) in self.faults.iter().enumerate() {
            if !f.kind.on_sensor() {
                continue;
            }
            let c = f.channel;
            if f.kind == FaultKind::SensorSpike {
                if !self.spiked[i] && t >= f.start {
                    self.spiked[i] = true;
                    out[c] += f.value;
                }
                continue;
            }
            if !f.active(t) {
                self.held[i] = None;
                continue;
            }
            match f.kind {
                FaultKind::SensorDropout => out[c] = f64::NAN,
                FaultKind::SensorBias => out[c] += f.value,
                FaultKind::SensorStuck => out[c] = *self.held[i].get_or_insert(out[c]),
                FaultKind::SensorDelay => {
                    let lag = ((f.value / self.dt).round() as usize).min(n - 1);
                    let old = self.history[(self.head + n - lag) % n][c];
                    // Before the run has that much history the first reading stands in.
                    out[c] = if old.is_nan() { y[c] } else { old };
                }
                _ => {}
            }
        }
        out
    }

    /// The spool commands the valves follow at `t`: a stuck spool holds its opening.
    pub fn command(&self, t: f64, cmd: [f64; 2]) -> [f64; 2] {
        let mut out = cmd;
        for f in &self.faults {
            if f.kind == FaultKind::ValveStuck && f.active(t) {
                out[f.channel] = f.value;
            }
        }
        out
    }

    /// The plant's changes at `t`.
    pub fn plant_effects(&self, t: f64) -> FaultEffects {
        let p = &self.plant;
        let mut e = FaultEffects::NONE;
        let mut supply = f64::INFINITY;
        let mut leak = [0.0; 2];
        for f in self.faults.iter().filter(|f| f.active(t)) {
            match f.kind {
                FaultKind::SupplyDrop => supply = supply.min(f.value),
                FaultKind::Payload => e.extra_mass += f.value,
                FaultKind::Leak => leak[f.channel] += f.value,
                _ => {}
            }
        }
        for (side, &c) in leak.iter().enumerate() {
            if c > 0.0 {
                let v = ValveParams {
                    sonic_conductance: c,
                    ..p.valve
                };
                e.leak[side] = Some(Valve::from_params(
                    &v,
                    p.rho0,
                    p.supply_pressure,
                    p.atmospheric_pressure,
                ));
            }
        }
        if supply.is_finite() {
            e.valve = Some(Valve::from_params(
                &p.valve,
                p.rho0,
                supply,
                p.atmospheric_pressure,
            ));
        }
        e
    }

    /// True if the NMPC is made to fail at `t` (an `nmpc_failure` acts).
    pub fn nmpc_failure(&self, t: f64) -> bool {
        self.faults
            .iter()
            .any(|f| f.kind == FaultKind::NmpcFailure && f.active(t))
    }

    /// The delay of the controller's step at `t` (0: none), s.
    pub fn overrun(&self, t: f64) -> f64 {
        self.faults
            .iter()
            .filter(|f| f.kind == FaultKind::Overrun && f.active(t))
            .map(|f| f.value)
            .fold(0.0, f64::max)
    }
}
