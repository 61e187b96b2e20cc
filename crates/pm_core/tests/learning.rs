//! Online learning of the carriage equation (5) (`[controller.learning]`, `pm_core::learning`; the RLS is
//! tests/learning_rls.rs, the closed loop tests/learning_closed_loop.rs): the basis (the starting model
//! reproduced, the force exact in the signals, its Jacobian), the estimator on a synthetic carriage that
//! obeys (5) exactly (it learns the true F_l - F_r, no drift at rest, holds, non-finite samples) and the
//! model in use (a tracking-error revert, reset_fault at the revert rate).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod learning_common;
use pm_core::cascade::HysteresisModel;
use pm_core::consts::DL_MAX;
use pm_core::learning::{
    Basis, InUse, LearningConfig, Model, OnlineEstimator, Reason, Signals, Slot, State, N_SLOTS,
};
use pm_core::limits::Section;
use pm_core::model::OBSERVER_FRICTION_SMOOTHING;
use pm_core::params::{AxisModel, ForceMap, FrictionParams, HysteresisParams};

/// Inner sample time, s.
const DT: f64 = 1e-3;
/// NMPC sample time of the default controller, s.
const TS: f64 = 5e-3;

use learning_common::{learning_on, Rng};

// ---------------------------------------------------------------------------------------------------
// Basis
// ---------------------------------------------------------------------------------------------------

/// The model force that the estimator's residual holds, `F_l - F_r - F_R(v) - (F_H,l - F_H,r)`, with
/// `h_unit = (F_H,l - F_H,r) / F_s` (the observer's friction smoothing, as the controller forms it).
fn model_force(m: &Model, [x, v, p_l, p_r]: [f64; 4], h_unit: f64) -> f64 {
    m.axis.net_force(x, p_l, p_r)
        - m.friction
            .map_or(0.0, |f| f.smoothed(v, OBSERVER_FRICTION_SMOOTHING))
        - m.hysteresis.map_or(0.0, |h| h.force * h_unit)
}

/// The starting models of the basis tests: the datasheet model bare, with the rig's friction, and the
/// martens map with friction and a hysteresis.
fn start_models() -> Vec<(&'static str, Model)> {
    let martens = AxisModel {
        force_map: ForceMap::MARTENS,
        mass: 42.0,
        ..AxisModel::NOMINAL
    };
    vec![
        (
            "nominal",
            Model {
                axis: AxisModel::NOMINAL,
                friction: None,
                hysteresis: None,
            },
        ),
        (
            "nominal, friction",
            Model {
                axis: AxisModel::NOMINAL,
                friction: Some(FrictionParams::RIG),
                hysteresis: None,
            },
        ),
        (
            "martens, friction, hysteresis",
            Model {
                axis: martens,
                friction: Some(FrictionParams {
                    coulomb: 9.0,
                    static_force: 16.0,
                    stribeck_velocity: 0.03,
                    viscous: 80.0,
                }),
                hysteresis: Some(HysteresisParams {
                    force: 40.0,
                    ..HysteresisParams::DEFAULT
                }),
            },
        ),
    ]
}

/// A random point `(x, v, p_l, p_r)` of the stroke and `h_unit`.
fn random_point(rng: &mut Rng) -> ([f64; 4], f64) {
    (
        [
            rng.uniform(0.0, DL_MAX),
            rng.uniform(-1.0, 1.0),
            rng.uniform(1e5, 8e5),
            rng.uniform(1e5, 8e5),
        ],
        rng.uniform(-2.0, 2.0),
    )
}

/// `model_of(start_values)` is the starting model: its force F_l - F_r, friction (a friction of zero force
/// where the model has none) and hysteresis reproduce the starting model's to rounding, whether the
/// friction and hysteresis are learned or not, and its mass is the model's.
#[test]
fn the_start_values_give_the_starting_model() {
    let mut rng = Rng(3);
    for (name, start) in start_models() {
        let basis = Basis::new(&start);
        let values = basis.start_values();
        for (fl, hl) in [(true, true), (false, false), (true, false), (false, true)] {
            let m = basis.model_of(&values, fl, hl);
            assert_eq!(m.axis.mass, start.axis.mass, "{name}");
            assert_eq!(m.axis.volume, start.axis.volume, "{name}");
            for _ in 0..500 {
                let ([x, v, p_l, p_r], h) = random_point(&mut rng);
                let want = start.axis.net_force(x, p_l, p_r);
                let got = m.axis.net_force(x, p_l, p_r);
                let scale = start.axis.force_map.force(x, p_l).abs()
                    + start.axis.force_map.force(DL_MAX - x, p_r).abs();
                assert!(
                    (got - want).abs() <= 1e-12 * scale,
                    "{name}: F_l - F_r {got} vs {want} at {x}, {p_l}, {p_r}"
                );
                let fr = |f: Option<FrictionParams>| {
                    f.map_or(0.0, |f| f.smoothed(v, OBSERVER_FRICTION_SMOOTHING))
                };
                let (want, got) = (fr(start.friction), fr(m.friction));
                assert!(
                    (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
                    "{name}: friction {got} vs {want} at v = {v}"
                );
                let fh = |hy: Option<HysteresisParams>| hy.map_or(0.0, |p| p.force * h);
                assert_eq!(fh(m.hysteresis), fh(start.hysteresis), "{name}");
            }
        }
    }
}

/// What the estimator relies on: for any values, the model force of `model_of(values)` at the pressures
/// corrected by the values' offset difference (`p_l - b/2`, `p_r + b/2`) is the starting model's part
/// that no slot carries plus [`Signals::force`] of the values (exact, also in the bilinear offset), at
/// random points of the stroke; and [`Signals::jacobian`] is its derivative.
#[test]
fn the_model_force_is_exact_in_the_signals() {
    let mut rng = Rng(5);
    for (name, start) in start_models() {
        let basis = Basis::new(&start);
        let s = basis.start_values();
        let m0 = basis.model_of(&s, true, true);
        for _ in 0..200 {
            let mut values = s;
            for slot in Slot::ALL {
                let i = slot as usize;
                values[i] = match slot {
                    Slot::Fbar0 | Slot::Fbar1 | Slot::Fbar2 | Slot::Fbar3 => {
                        s[i] * rng.uniform(0.6, 1.6)
                    }
                    Slot::FOdd1 | Slot::FOdd3 => rng.uniform(-300.0, 300.0),
                    Slot::Coulomb => rng.uniform(0.0, 30.0),
                    Slot::Static => rng.uniform(-5.0, 10.0),
                    Slot::Viscous => rng.uniform(0.0, 150.0),
                    Slot::Hysteresis => rng.uniform(0.0, 100.0),
                    Slot::Mass => rng.uniform(15.0, 60.0),
                    Slot::Offset => rng.uniform(-1e5, 1e5),
                };
            }
            let m = basis.model_of(&values, true, true);
            assert_eq!(m.axis.mass, values[Slot::Mass as usize]);
            let half = 0.5 * values[Slot::Offset as usize];
            for _ in 0..20 {
                let (meas, h) = random_point(&mut rng);
                let mut sig = Signals::default();
                basis.signals(meas, h, &mut sig);
                sig.rest = model_force(&m0, meas, h) - sig.force(&s, false);
                let [x, v, p_l, p_r] = meas;
                let got = model_force(&m, [x, v, p_l - half, p_r + half], h);
                let want = sig.force(&values, true);
                let scale = model_force(&m0, meas, h).abs() + got.abs() + 1.0;
                assert!(
                    (got - want).abs() <= 1e-10 * scale,
                    "{name}: {got} vs {want} at {meas:?}, h {h}, values {values:?}"
                );
                // The Jacobian: central differences of the exact force.
                let jac = sig.jacobian(&values);
                assert_eq!(jac[Slot::Mass as usize], 0.0);
                for slot in Slot::ALL {
                    let i = slot as usize;
                    if slot == Slot::Mass {
                        continue;
                    }
                    let step = 1e-6 * (values[i].abs() + 1.0);
                    let (mut up, mut down) = (values, values);
                    up[i] += step;
                    down[i] -= step;
                    let fd = (sig.force(&up, true) - sig.force(&down, true)) / (2.0 * step);
                    assert!(
                        (fd - jac[i]).abs() <= 1e-5 * (fd.abs() + 1.0),
                        "{name}: d/d{} {fd} vs {}",
                        slot.name(),
                        jac[i]
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// The estimator on a synthetic carriage
// ---------------------------------------------------------------------------------------------------

/// The true axis of the synthetic carriage: the martens map, the nominal mass.
const TRUTH: AxisModel = AxisModel {
    force_map: ForceMap::MARTENS,
    ..AxisModel::NOMINAL
};

/// A carriage that obeys (5) exactly, `m a = F_l - F_r - F_R(v)` with the martens force map (4) and the
/// rig's friction (the plant's), measured without noise. The motion is persistently exciting: the
/// position `0.155 + 0.1 sin(w1 t) + 0.012 sin(w2 t)` m (over [0.043, 0.267] m, up to 0.38 m/s), the mean
/// pressure `3.7 + 1.4 sin(w3 t + 0.3)` bar, incommensurate frequencies; the pressure difference is what
/// (5) needs. `hold_at` holds it still instead: at rest at that position, `F_l - F_r = 0`, the mean
/// pressure still moving.
fn carriage(t: f64, hold_at: Option<f64>) -> [f64; 4] {
    let (w1, w2, w3) = (
        2.0 * std::f64::consts::PI * 0.4,
        2.0 * std::f64::consts::PI * 1.7,
        2.0 * std::f64::consts::PI * 0.23,
    );
    let (x, v, a) = match hold_at {
        Some(x) => (x, 0.0, 0.0),
        None => (
            0.155 + 0.1 * (w1 * t).sin() + 0.012 * (w2 * t).sin(),
            0.1 * w1 * (w1 * t).cos() + 0.012 * w2 * (w2 * t).cos(),
            -0.1 * w1 * w1 * (w1 * t).sin() - 0.012 * w2 * w2 * (w2 * t).sin(),
        ),
    };
    let p_mean = 3.7e5 + 1.4e5 * (w3 * t + 0.3).sin();
    let need = TRUTH.mass * a + FrictionParams::RIG.force(v);
    // Fbar(x) p_l - f(x) - (Fbar(d - x) p_r - f(d - x)) = need, p_l + p_r = 2 p_mean.
    let fm = &TRUTH.force_map;
    let (bl, br) = (fm.fbar.eval(x), fm.fbar.eval(DL_MAX - x));
    let p_l = (need + fm.f.eval(x) - fm.f.eval(DL_MAX - x) + br * 2.0 * p_mean) / (bl + br);
    [x, v, p_l, 2.0 * p_mean - p_l]
}

/// The estimator fed as the controller feeds it: the controller's hysteresis model (the plant's
/// defaults, its slip force learned from 0) on the measured contraction, the force of the model in use.
struct Feeder {
    est: OnlineEstimator,
    hyst: HysteresisModel,
}

impl Feeder {
    fn new(cfg: LearningConfig, start: &Model) -> Self {
        let h = start.hysteresis.unwrap_or(HysteresisParams {
            force: 0.0,
            ..HysteresisParams::DEFAULT
        });
        Feeder {
            est: OnlineEstimator::new(cfg, start, DT, TS).unwrap(),
            hyst: HysteresisModel::new(h, DL_MAX),
        }
    }

    /// One sample as the sensors read it: the controller corrects the pressures by the offsets in use
    /// and forms the force of the model in use there.
    fn observe(&mut self, meas: [f64; 4], hold: bool) -> bool {
        let [b_l, b_r] = self.est.offsets();
        let [x, v, p_l, p_r] = meas;
        let used = [x, v, p_l - b_l, p_r - b_r];
        let h = self.hyst.unit_net(x, used[2], used[3], DL_MAX);
        self.hyst.update(x, DL_MAX);
        let force = model_force(&self.est.model(), used, h);
        self.est.observe(meas, force, h, 0.0, hold)
    }

    /// `seconds` of the carriage from `t0` (held at `hold_at`, if given), every sample with `hold`.
    fn run(&mut self, t0: f64, seconds: f64, hold_at: Option<f64>, hold: bool) {
        let n = (seconds / DT).round() as usize;
        for k in 0..n {
            self.observe(carriage(t0 + k as f64 * DT, hold_at), hold);
        }
    }
}

/// The controller's starting model of the synthetic tests: the datasheet model, no friction.
fn datasheet() -> Model {
    Model {
        axis: AxisModel::NOMINAL,
        friction: None,
        hysteresis: None,
    }
}

/// The largest |F_l - F_r - (F_l - F_r)_true| of `model` over x in [0.02, 0.29] m and both pressures in
/// [1.5, 6.5] bar, as a fraction of the largest |(F_l - F_r)_true| there.
fn force_error(model: &AxisModel) -> f64 {
    let (mut worst, mut span) = (0.0f64, 0.0f64);
    for i in 0..=27 {
        let x = 0.02 + 0.01 * f64::from(i);
        for j in 0..=10 {
            for k in 0..=10 {
                let (p_l, p_r) = (1.5e5 + 0.5e5 * f64::from(j), 1.5e5 + 0.5e5 * f64::from(k));
                let truth = TRUTH.net_force(x, p_l, p_r);
                worst = worst.max((model.net_force(x, p_l, p_r) - truth).abs());
                span = span.max(truth.abs());
            }
        }
    }
    worst / span
}

fn assert_within_bounds(est: &OnlineEstimator, what: &str) {
    for s in Slot::ALL {
        let v = est.values()[s as usize];
        let [lo, hi] = est.bounds(s);
        assert!(
            v.is_finite() && lo <= v && v <= hi,
            "{what}: {} = {v} outside [{lo}, {hi}]",
            s.name()
        );
    }
}

/// On the synthetic carriage the estimator, starting from the datasheet model without friction, learns
/// the true force F_l - F_r within 1 % over the working range (the datasheet model is 10 % off), the
/// friction close to the rig's, no hysteresis.
#[test]
fn the_estimator_learns_the_true_force_of_a_synthetic_carriage() {
    let mut f = Feeder::new(learning_on(), &datasheet());
    let before = force_error(&f.est.model().axis);
    let mut max_p: f64 = 0.0;
    let mut min_p = f64::INFINITY;
    for k in 0..120_000 {
        let m = carriage(k as f64 * DT, None);
        max_p = max_p.max(m[2]).max(m[3]);
        min_p = min_p.min(m[2]).min(m[3]);
        f.observe(m, false);
        if k % 1000 == 0 {
            assert_within_bounds(&f.est, "learning");
        }
    }
    let m = f.est.model();
    let after = force_error(&m.axis);
    let c = f.est.counts();
    let v = f.est.values();
    println!(
        "F_l - F_r error: start {:.2} %, learned {:.3} %; pressures [{:.2}, {:.2}] bar; counts {c:?}; friction {:?}, hysteresis {:?}",
        before * 100.0,
        after * 100.0,
        min_p * 1e-5,
        max_p * 1e-5,
        m.friction,
        m.hysteresis.map(|h| h.force)
    );
    assert!(
        min_p > 1.2e5 && max_p < 7e5,
        "the synthetic pressures [{min_p}, {max_p}] Pa are not physical"
    );
    assert!(before > 0.05, "the start is too close to learn anything");
    assert!(after < 0.01, "learned F_l - F_r {:.3} % off", after * 100.0);
    assert!(c.updates > 10_000, "{c:?}");
    let fr = m.friction.unwrap();
    assert!((fr.coulomb - 15.0).abs() < 1.5, "{fr:?}");
    assert!((fr.viscous - 50.0).abs() < 5.0, "{fr:?}");
    assert!(v[Slot::Hysteresis as usize] < 2.0, "{v:?}");
    assert!(m.axis.validate(Section::ControllerModel).is_ok());
}

/// Learn for a while, then the same estimator in a second phase; returns it with its values after the
/// first.
fn learned_for(seconds: f64) -> (Feeder, [f64; N_SLOTS]) {
    let mut f = Feeder::new(learning_on(), &datasheet());
    f.run(0.0, seconds, None, false);
    let v = *f.est.values();
    assert!(f.est.counts().updates > 0);
    (f, v)
}

/// While the axis holds still (v = 0, the pressures still moving) no sample excites the estimate: no
/// update, every value unchanged bit for bit, the update instants counted as unexcited.
#[test]
fn the_estimator_does_not_drift_while_the_axis_holds_still() {
    let (mut f, _) = learned_for(10.0);
    // The carriage stops where it is (the filtered speed falls below the excitation within 0.15 s).
    let x = carriage(10.0, None)[0];
    f.run(10.0, 0.5, Some(x), false);
    let (c0, v) = (f.est.counts(), *f.est.values());
    f.run(10.5, 20.0, Some(x), false);
    let c = f.est.counts();
    assert_eq!(c.updates, c0.updates, "{c:?}");
    assert_eq!(c.unexcited, c0.unexcited + 4000, "{c:?}");
    assert_eq!(f.est.values(), &v);
    // Moving again, it learns again.
    f.run(30.5, 2.0, None, false);
    assert!(f.est.counts().updates > c.updates);
}

/// `hold = true` (the supervisor's level 2 and above) stops the updates while the carriage moves and puts
/// the last good model in use (the state `held`, the reason `supervisor`); released, the estimator
/// learns again once its filters settled.
#[test]
fn a_hold_stops_the_updates() {
    let (mut f, _) = learned_for(10.0);
    let c0 = f.est.counts();
    for k in 0..5000 {
        f.observe(carriage(10.0 + k as f64 * DT, None), true);
    }
    let c = f.est.counts();
    assert_eq!(c.updates, c0.updates, "{c:?}");
    let st = f.est.status();
    assert_eq!(st.state, State::Held);
    assert_eq!(st.in_use, InUse::LastGood);
    assert_eq!(st.reason, Some(Reason::Supervisor));
    let (_, good) = f.est.prior_and_last_good();
    assert_eq!(f.est.values(), good);
    f.run(15.0, 2.0, None, false);
    assert!(f.est.counts().updates > c.updates);
    assert_eq!(f.est.status().state, State::Learning);
}

/// A non-finite measurement, force or hysteresis regressor is ignored (no change, false) and does not
/// reach the filters: the values stay finite and within their bounds, and learning goes on after it.
#[test]
fn a_non_finite_sample_is_ignored() {
    let (mut f, v) = learned_for(10.0);
    let meas = carriage(10.0, None);
    let h = f.hyst.unit_net(meas[0], meas[2], meas[3], DL_MAX);
    let force = model_force(&f.est.model(), meas, h);
    let c0 = f.est.counts();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..4 {
            let mut m = meas;
            m[i] = bad;
            assert!(!f.est.observe(m, force, h, 0.0, false));
            assert_eq!(f.est.values(), &v);
        }
        assert!(!f.est.observe(meas, bad, h, 0.0, false));
        assert!(!f.est.observe(meas, force, bad, 0.0, false));
        assert_eq!(f.est.values(), &v);
    }
    assert_eq!(f.est.counts().updates, c0.updates);
    let c1 = f.est.counts();
    f.run(10.0, 5.0, None, false);
    assert!(f.est.counts().updates > c1.updates);
    assert_within_bounds(&f.est, "after non-finite samples");
    assert!(force_error(&f.est.model().axis) < force_error(&datasheet().axis));
}

// ---------------------------------------------------------------------------------------------------
// The model in use: reverts, reset_fault, the rate limit
// ---------------------------------------------------------------------------------------------------

/// A filtered |e_x| above `max_tracking_error` while the estimate is in use reverts it (reason
/// `tracking_error`): the last good model or the prior goes in use within the revert's rate, and
/// learning resumes 2 s later.
#[test]
fn a_large_tracking_error_reverts_the_learned_model() {
    let (mut f, _) = learned_for(8.0);
    assert_eq!(f.est.status().in_use, InUse::Estimate);
    let t0 = 8.0;
    for k in 0..1000 {
        let m = carriage(t0 + k as f64 * DT, None);
        let [b_l, b_r] = f.est.offsets();
        let used = [m[0], m[1], m[2] - b_l, m[3] - b_r];
        let h = f.hyst.unit_net(m[0], used[2], used[3], DL_MAX);
        f.hyst.update(m[0], DL_MAX);
        let force = model_force(&f.est.model(), used, h);
        // 5 mm of tracking error: the loop got worse.
        f.est.observe(m, force, h, 5e-3, false);
    }
    let st = f.est.status();
    assert_eq!(st.reason, Some(Reason::TrackingError), "{st:?}");
    assert_eq!(st.state, State::Reverted);
    assert!(st.reverts >= 1);
    let (prior, good) = f.est.prior_and_last_good();
    let target = if st.in_use == InUse::Prior {
        prior
    } else {
        good
    };
    assert_eq!(f.est.values(), target, "{st:?}");
    assert_within_bounds(&f.est, "reverted");
}

/// `revert_to_prior` (the supervisor's `reset_fault`) puts the prior in use, moving no value faster than
/// ten prior standard deviations per `model_rate`; the estimate restarts from the prior.
#[test]
fn reset_fault_puts_the_prior_in_use_at_the_revert_rate() {
    let (mut f, _) = learned_for(8.0);
    let cfg = learning_on();
    let basis = Basis::new(&datasheet());
    let scale = basis.scales(&basis.start_values());
    let step_max = scale.map(|s| 10.0 * s * cfg.update_interval / cfg.model_rate);
    f.est.revert_to_prior();
    assert_eq!(f.est.status().reason, Some(Reason::ResetFault));
    let (prior, _) = f.est.prior_and_last_good();
    let prior = *prior;
    assert_eq!(f.est.estimate(), &prior);
    let mut before = *f.est.values();
    for k in 0..1000 {
        f.observe(carriage(8.0 + k as f64 * DT, None), false);
        let now = *f.est.values();
        for i in 0..N_SLOTS {
            assert!(
                (now[i] - before[i]).abs() <= step_max[i] * (1.0 + 1e-9),
                "{}: {} -> {}",
                Slot::ALL[i].name(),
                before[i],
                now[i]
            );
        }
        before = now;
    }
    assert_eq!(f.est.values(), &prior);
    assert_eq!(f.est.status().in_use, InUse::Prior);
}
