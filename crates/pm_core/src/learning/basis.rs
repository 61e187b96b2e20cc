//! The learned parameters of the carriage equation (5) and its regressors in them.
//!
//! `m a = F_l - F_r - F_R(v) - F_U` with the force map (4) `F = Fbar(dl) p - f(dl)` is affine in these
//! physical values ([`Slot`]):
//! - `Fbar` at the contractions `0, d/3, 2 d/3, d` (m^2, `d = dl_max`): the cubic Fbar through them;
//! - the odd part of f about mid-stroke, `delta_f(dl) = c_1 s + c_3 s^3` with `s = (2 dl - d)/d` (N), added
//!   to the model's f. `F_l - F_r` holds f only as `f(x) - f(d - x)`, f's odd part: its even part (f0
//!   exactly, and of f1, f2 only `f1 + d f2`) cancels and stays the model's;
//! - the friction's Coulomb force `F_C`, its static excess `F_S - F_C` and viscous coefficient `d_v` (the
//!   model's `v_s` kept, without friction in the model the rig's 0.02 m/s), smoothed at zero velocity as
//!   the observer's friction is;
//! - the slip force `F_s` of the muscles' hysteresis (N): the controller's Maxwell-slip model
//!   (`cascade::HysteresisModel`, the plant's, with the model's deflection and element count, or the
//!   plant's defaults without hysteresis in the model) is linear in it;
//! - the mass `m` (kg). With the whole force map learned it must stay fixed: (5) determines only forces
//!   over mass;
//! - the difference `b = b_l - b_r` of the pressure sensors' offsets (Pa): a sensor reads `p + b_i`, and
//!   the controller uses `p_l,S - b/2` and `p_r,S + b/2`. Only the difference is determined by (5): a
//!   common offset `b_c` changes `F_l - F_r = Fbar(x) p_l - Fbar(d - x) p_r - ...` by `-b_c (Fbar(x) -
//!   Fbar(d - x)) = -2 b_c O(x)`, with `O` Fbar's odd part about mid-stroke, whatever the pressures: an
//!   odd cubic in `s`, which f's learned odd part carries exactly (and without learning the observer
//!   takes up). The difference changes it by `-b (Fbar(x) + Fbar(d - x))/2`, even about mid-stroke and
//!   beside pressure-proportional terms, which neither f's odd part nor Fbar can take: a one-sided
//!   offset is learned as an offset, not into the force map. The force (4) at the corrected pressures is
//!   bilinear in Fbar and the offset: [`Signals`] keeps the raw products apart so that the force of any
//!   values is exact, and the regression is linearised at the estimate.
//!
//! The regressor of a slot is the partial derivative of the residual `F_l - F_r - F_R(v) - m a` by its
//! value.

use crate::model::OBSERVER_FRICTION_SMOOTHING;
use crate::params::{AxisModel, FrictionParams, HysteresisParams};
use crate::poly::Cubic;

/// Number of slots.
pub const N_SLOTS: usize = 12;

/// One learned value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// Fbar at contraction 0, m^2.
    Fbar0 = 0,
    /// Fbar at d/3.
    Fbar1,
    /// Fbar at 2d/3.
    Fbar2,
    /// Fbar at d.
    Fbar3,
    /// Coefficient c_1 of f's learned odd part, N.
    FOdd1,
    /// Coefficient c_3 of f's learned odd part, N.
    FOdd3,
    /// Coulomb force F_C, N.
    Coulomb,
    /// Static excess F_S - F_C, N.
    Static,
    /// Viscous coefficient d_v, N s/m.
    Viscous,
    /// Slip force F_s of the hysteresis, N.
    Hysteresis,
    /// Mass, kg.
    Mass,
    /// Difference of the pressure sensors' offsets b_l - b_r, Pa (a sensor reads p + b_i).
    Offset,
}

impl Slot {
    /// Every slot in order.
    pub const ALL: [Slot; N_SLOTS] = [
        Slot::Fbar0,
        Slot::Fbar1,
        Slot::Fbar2,
        Slot::Fbar3,
        Slot::FOdd1,
        Slot::FOdd3,
        Slot::Coulomb,
        Slot::Static,
        Slot::Viscous,
        Slot::Hysteresis,
        Slot::Mass,
        Slot::Offset,
    ];
    /// The four Fbar slots.
    pub const FBAR: [Slot; 4] = [Slot::Fbar0, Slot::Fbar1, Slot::Fbar2, Slot::Fbar3];

    /// The slot's name (the key of its column in results).
    pub fn name(self) -> &'static str {
        match self {
            Slot::Fbar0 => "fbar_0",
            Slot::Fbar1 => "fbar_1",
            Slot::Fbar2 => "fbar_2",
            Slot::Fbar3 => "fbar_3",
            Slot::FOdd1 => "f_odd_1",
            Slot::FOdd3 => "f_odd_3",
            Slot::Coulomb => "coulomb",
            Slot::Static => "static_excess",
            Slot::Viscous => "viscous",
            Slot::Hysteresis => "hysteresis",
            Slot::Mass => "mass",
            Slot::Offset => "pressure_offset",
        }
    }

    /// The unit of its value.
    pub fn unit(self) -> &'static str {
        match self {
            Slot::Fbar0 | Slot::Fbar1 | Slot::Fbar2 | Slot::Fbar3 => "m^2",
            Slot::FOdd1 | Slot::FOdd3 | Slot::Coulomb | Slot::Static | Slot::Hysteresis => "N",
            Slot::Viscous => "N s/m",
            Slot::Mass => "kg",
            Slot::Offset => "Pa",
        }
    }
}

/// A model of the controller: axis (force map, mass), friction and hysteresis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Force map, mass and the rest of the axis.
    pub axis: AxisModel,
    /// Guideway friction (None: none).
    pub friction: Option<FrictionParams>,
    /// Hysteresis of the force characteristic (None: none).
    pub hysteresis: Option<HysteresisParams>,
}

/// The parametrisation around the controller's starting model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis {
    base: AxisModel,
    base_friction: Option<FrictionParams>,
    /// The hysteresis whose slip force is learned (the model's, or the plant's defaults).
    hysteresis: HysteresisParams,
    base_hysteresis: Option<HysteresisParams>,

    stribeck_velocity: f64,
    /// Coefficients of the Lagrange polynomials of the Fbar nodes: `L_j(dl) = sum_k lag[j][k] dl^k`.
    lag: [[f64; 4]; 4],
}

impl Basis {
    /// Around the starting model `start`.
    pub fn new(start: &Model) -> Self {
        let (model, friction) = (&start.axis, start.friction.as_ref());
        let d = model.dl_max;
        let nodes = [0.0, d / 3.0, 2.0 * d / 3.0, d];
        let mut lag = [[0.0; 4]; 4];
        for (j, row) in lag.iter_mut().enumerate() {
            // prod_{m != j} (dl - n_m) / (n_j - n_m), expanded.
            let mut c = [1.0, 0.0, 0.0, 0.0];
            let mut den = 1.0;
            for (m, &n) in nodes.iter().enumerate() {
                if m == j {
                    continue;
                }
                let mut next = [0.0; 4];
                for k in 0..4 {
                    next[k] -= n * c[k];
                    if k + 1 < 4 {
                        next[k + 1] += c[k];
                    }
                }
                c = next;
                den *= nodes[j] - n;
            }
            *row = c.map(|v| v / den);
        }
        Basis {
            base: *model,
            base_friction: start.friction,
            hysteresis: start.hysteresis.unwrap_or(HysteresisParams {
                force: 0.0,
                ..HysteresisParams::DEFAULT
            }),
            base_hysteresis: start.hysteresis,

            stribeck_velocity: friction.map_or(FrictionParams::RIG.stribeck_velocity, |f| {
                f.stribeck_velocity
            }),
            lag,
        }
    }

    /// The values of the starting model.
    pub fn start_values(&self) -> [f64; N_SLOTS] {
        let d = self.base.dl_max;
        let fb = &self.base.force_map.fbar;
        let (c, e, dv) = self.base_friction.map_or((0.0, 0.0, 0.0), |f| {
            (f.coulomb, f.static_force - f.coulomb, f.viscous)
        });
        [
            fb.eval(0.0),
            fb.eval(d / 3.0),
            fb.eval(2.0 * d / 3.0),
            fb.eval(d),
            0.0,
            0.0,
            c,
            e,
            dv,
            self.hysteresis.force,
            self.base.mass,
            0.0,
        ]
    }

    /// The normalising scale of each slot (the RLS learns `value / scale`, prior standard deviation 1):
    /// the starting Fbar and mass, 500 N for f's odd part, 10 N, 10 N and 50 N s/m for the friction, 25 N for
    /// the hysteresis, 0.5 bar for the sensors' offsets (5 % of a 10-bar span). A weak
    /// prior: on `rig` a fifth of these for Fbar and f left the learned F_l - F_r 3.3 % off after a run of
    /// the paper's trajectory (the prior pulled the directions the run excites little), these 0.34 %.
    pub fn scales(&self, start: &[f64; N_SLOTS]) -> [f64; N_SLOTS] {
        let mut s = [0.0; N_SLOTS];
        for slot in Slot::ALL {
            let i = slot as usize;
            s[i] = match slot {
                Slot::Fbar0 | Slot::Fbar1 | Slot::Fbar2 | Slot::Fbar3 | Slot::Mass => start[i],
                Slot::FOdd1 | Slot::FOdd3 => 500.0,
                Slot::Coulomb | Slot::Static => 10.0,
                Slot::Viscous => 50.0,
                Slot::Hysteresis => 25.0,
                Slot::Offset => 0.5e5,
            };
        }
        s
    }

    /// The model of `values`: the learned friction only if `friction_learned` (else the starting one),
    /// the learned hysteresis only if `hysteresis_learned`.
    pub fn model_of(
        &self,
        values: &[f64; N_SLOTS],
        friction_learned: bool,
        hysteresis_learned: bool,
    ) -> Model {
        let mut m = self.base;
        let mut fbar = [0.0; 4];
        for (j, row) in self.lag.iter().enumerate() {
            for k in 0..4 {
                fbar[k] += values[j] * row[k];
            }
        }
        m.force_map.fbar = Cubic(fbar);
        // delta_f = c1 s + c3 s^3 with s = a + b dl.
        let (c1, c3) = (values[Slot::FOdd1 as usize], values[Slot::FOdd3 as usize]);
        let (a, b) = (-1.0, 2.0 / m.dl_max);
        let df = [
            c1 * a + c3 * a * a * a,
            c1 * b + 3.0 * c3 * a * a * b,
            3.0 * c3 * a * b * b,
            c3 * b * b * b,
        ];
        let f = self.base.force_map.f.0;
        m.force_map.f = Cubic([f[0] + df[0], f[1] + df[1], f[2] + df[2], f[3] + df[3]]);
        m.mass = values[Slot::Mass as usize];
        let friction = if friction_learned {
            let c = values[Slot::Coulomb as usize];
            Some(FrictionParams {
                coulomb: c,
                static_force: c + values[Slot::Static as usize],
                stribeck_velocity: self.stribeck_velocity,
                viscous: values[Slot::Viscous as usize],
            })
        } else {
            self.base_friction
        };
        let hysteresis = if hysteresis_learned {
            Some(HysteresisParams {
                force: values[Slot::Hysteresis as usize],
                ..self.hysteresis
            })
        } else {
            self.base_hysteresis
        };
        Model {
            axis: m,
            friction,
            hysteresis,
        }
    }

    /// The hysteresis whose slip force is learned (the model's, or the plant's defaults at force 0).
    pub fn hysteresis(&self) -> &HysteresisParams {
        &self.hysteresis
    }

    /// The raw signals of the measurement `(x, v, p_l, p_r)` (pressures as the sensors read them) with
    /// `h_unit = (F_H,l - F_H,r)/F_s` of the controller's hysteresis model (0 without) into `out`
    /// (see [`Signals`]; `rest` is left to the caller).
    #[inline]
    pub fn signals(&self, [x, v, p_l, p_r]: [f64; 4], h_unit: f64, out: &mut Signals) {
        let d = self.base.dl_max;
        let xr = d - x;
        for (j, row) in self.lag.iter().enumerate() {
            let c = Cubic(*row);
            let (l, r) = (c.eval(x), c.eval(xr));
            out.hl[j] = l;
            out.hr[j] = r;
            out.g[j] = l * p_l - r * p_r;
        }
        let s = (2.0 * x - d) / d;
        out.g[Slot::FOdd1 as usize] = -2.0 * s;
        out.g[Slot::FOdd3 as usize] = -2.0 * s * s * s;
        let z = (v / OBSERVER_FRICTION_SMOOTHING).tanh();
        let r = v / self.stribeck_velocity;
        out.g[Slot::Coulomb as usize] = -z;
        out.g[Slot::Static as usize] = -(-r * r).exp() * z;
        out.g[Slot::Viscous as usize] = -v;
        out.g[Slot::Hysteresis as usize] = -h_unit;
        out.g[Slot::Mass as usize] = 0.0;
        out.g[Slot::Offset as usize] = 0.0;
    }
}

/// The signals in which the force of (5) is exact for any values `w` (raw pressures, as the sensors read
/// them): `F(w) = rest + sum_j w_j (g_j - (w_b/2) (hl_j + hr_j)) + sum_k w_k g_k`, `w_b` the offsets'
/// difference, `j` over the four Fbar
/// slots (`g_j = L_j(x) p_l - L_j(d - x) p_r`, `hl_j = L_j(x)`, `hr_j = L_j(d - x)` with `L_j` the
/// Lagrange polynomials of the Fbar nodes), `k` over f's odd part, the friction and the hysteresis, and
/// `rest` the model's force that no slot carries. Linear in the raw signals, so it holds between
/// filtered signals too.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Signals {
    /// Regressors of the linear slots (the Fbar slots' at the raw pressures; mass and offsets 0).
    pub g: [f64; N_SLOTS],
    /// `L_j(x)`.
    pub hl: [f64; 4],
    /// `L_j(d - x)`.
    pub hr: [f64; 4],
    /// The model's force that no slot carries, N.
    pub rest: f64,
}

impl Signals {
    /// The force `F_l - F_r - F_H,l + F_H,r - F_R(v)` of the values `w` (without `rest` if `with_rest`
    /// is false).
    #[inline]
    pub fn force(&self, w: &[f64; N_SLOTS], with_rest: bool) -> f64 {
        let half = 0.5 * w[Slot::Offset as usize];
        let mut f = if with_rest { self.rest } else { 0.0 };
        for (j, wj) in w.iter().enumerate().take(4) {
            f += wj * (self.g[j] - half * (self.hl[j] + self.hr[j]));
        }
        let linear = Slot::FOdd1 as usize..=Slot::Hysteresis as usize;
        f += w[linear.clone()]
            .iter()
            .zip(&self.g[linear])
            .map(|(a, b)| a * b)
            .sum::<f64>();
        f
    }

    /// The partial derivatives of [`Signals::force`] by each value at `w` (the mass's 0).
    #[inline]
    pub fn jacobian(&self, w: &[f64; N_SLOTS]) -> [f64; N_SLOTS] {
        let half = 0.5 * w[Slot::Offset as usize];
        let mut out = self.g;
        let mut db = 0.0;
        for j in 0..4 {
            let h = self.hl[j] + self.hr[j];
            out[j] = self.g[j] - half * h;
            db -= 0.5 * w[j] * h;
        }
        out[Slot::Offset as usize] = db;
        out[Slot::Mass as usize] = 0.0;
        out
    }

    /// `self += a (raw - self)`, the first-order filter's step.
    #[inline]
    pub fn filter(&mut self, raw: &Signals, a: f64) {
        for (f, r) in self.g.iter_mut().zip(&raw.g) {
            *f += a * (r - *f);
        }
        for (f, r) in self.hl.iter_mut().zip(&raw.hl) {
            *f += a * (r - *f);
        }
        for (f, r) in self.hr.iter_mut().zip(&raw.hr) {
            *f += a * (r - *f);
        }
        self.rest += a * (raw.rest - self.rest);
    }
}
