//! Online learning in the closed loop (`[controller.learning]`): the scenario keys' errors, learning off
//! as the paper's controller bit for bit and on a better run, and the fault matrix with learning on (the
//! supervisor's rules, the learned values in their bounds, no update while the supervisor holds).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod fault_common;
mod learning_common;
use learning_common::learning_on;
use pm_core::cascade::CascadeConfig;
use pm_core::faults::Fault;
use pm_core::learning::{LearningConfig, Model, OnlineEstimator, Slot};
use pm_core::metrics::Metrics;
use pm_core::params::HysteresisParams;
use pm_core::scenario::SimConfig;
use pm_core::scenario_file::{ConfigError, ScenarioFile};
use pm_core::simulation::fault_matrix::{self, CASES};
use pm_core::simulation::{simulate, simulate_with, Sample, SampleSink, SimOutput};
use pm_core::trajectory::Reference;
use pm_core::Error;
// ---------------------------------------------------------------------------------------------------
// Scenario keys
// ---------------------------------------------------------------------------------------------------

/// The key a refused scenario names.
fn refused_key(toml: &str) -> String {
    match ScenarioFile::from_toml(toml) {
        Ok(_) => panic!("accepted:\n{toml}"),
        Err(ConfigError::Core(Error::InvalidInput { field, .. })) => field.to_string(),
        Err(ConfigError::Invalid(m)) => m.split(':').next().unwrap_or("").to_string(),
        Err(e) => panic!("{e:?} for\n{toml}"),
    }
}

/// Each bad key of `[controller.learning]` and `[controller.model.hysteresis]` is refused naming it: the
/// core's InvalidInput, or for a value outside its schema range the schema's message that starts with
/// the key.
#[test]
fn bad_learning_and_hysteresis_keys_are_refused_naming_the_key() {
    let on = "base = \"rig\"\n[controller.learning]\nenabled = true\n";
    let cases: Vec<(String, &str)> = vec![
        // Bounds that exclude the model's value (the datasheet model, no friction, no hysteresis).
        (
            format!("{on}[controller.learning.bounds]\nfbar = [1.1, 2.0]\n"),
            "controller.learning.bounds.fbar",
        ),
        (
            format!("{on}[controller.learning.bounds]\nfbar = [2.0, 0.5]\n"),
            "controller.learning.bounds.fbar",
        ),
        (
            format!("{on}[controller.learning.bounds]\nf_odd = [1.0, 50.0]\n"),
            "controller.learning.bounds.f_odd",
        ),
        (
            format!("{on}[controller.learning.bounds]\ncoulomb = [1.0, 5.0]\n"),
            "controller.learning.bounds.coulomb",
        ),
        (
            format!("{on}[controller.learning.bounds]\nstatic_excess = [1.0, 5.0]\n"),
            "controller.learning.bounds.static_excess",
        ),
        (
            format!("{on}[controller.learning.bounds]\nviscous = [10.0, 20.0]\n"),
            "controller.learning.bounds.viscous",
        ),
        (
            format!("{on}[controller.learning.bounds]\nhysteresis = [10.0, 20.0]\n"),
            "controller.learning.bounds.hysteresis",
        ),
        (
            format!("{on}force_map = false\nmass = true\n[controller.learning.bounds]\nmass = [40.0, 50.0]\n"),
            "controller.learning.bounds.mass",
        ),
        // The model's friction is outside a bound given.
        (
            format!("{on}[controller.learning.bounds]\ncoulomb = [0.0, 10.0]\n[controller.model]\nfriction = true\n"),
            "controller.learning.bounds.coulomb",
        ),
        (format!("{on}forgetting_factor = 0.0\n"), "controller.learning.forgetting_factor"),
        (format!("{on}forgetting_factor = 1.5\n"), "controller.learning.forgetting_factor"),
        (
            "base = \"rig\"\n[controller.learning]\nforgetting_factor = 1.5\n".into(),
            "controller.learning.forgetting_factor",
        ),
        (format!("{on}mass = true\n"), "controller.learning.mass"),
        (format!("{on}update_interval = 2.5e-3\n"), "controller.learning.update_interval"),
        (format!("{on}update_interval = 5e-4\n"), "controller.learning.update_interval"),
        (
            format!("{on}force_map = false\nfriction = false\nhysteresis = false\nmass = false\noffsets = false\n"),
            "controller.learning.enabled",
        ),
        (
            "base = \"rig\"\n[controller.model.hysteresis]\nforce = -1.0\n".into(),
            "controller.model.hysteresis.force",
        ),
        (
            "base = \"rig\"\n[controller.model.hysteresis]\nelements = 0\n".into(),
            "controller.model.hysteresis.elements",
        ),
        (
            "base = \"rig\"\n[controller.model.hysteresis]\nelements = 65\n".into(),
            "controller.model.hysteresis.elements",
        ),
        (
            "base = \"rig\"\n[controller.model.hysteresis]\ndeflection = 0.0\n".into(),
            "controller.model.hysteresis.deflection",
        ),
    ];
    let mut wrong = Vec::new();
    for (toml, key) in &cases {
        let got = refused_key(toml);
        if got != *key {
            wrong.push(format!("{key}: named {got:?} for\n{toml}"));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // The ranges the schema checks first are the core's too (for a configuration built without a
    // scenario file): InvalidInput naming the key.
    let field = |r: pm_core::Result<()>| match r {
        Err(Error::InvalidInput { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    for lambda in [0.0, 1.5, f64::NAN] {
        let cfg = CascadeConfig {
            learning: LearningConfig {
                forgetting_factor: lambda,
                ..learning_on()
            },
            ..CascadeConfig::default()
        };
        assert_eq!(
            field(cfg.validate()),
            "controller.learning.forgetting_factor"
        );
    }
    for (h, key) in [
        (
            HysteresisParams {
                force: -1.0,
                ..HysteresisParams::DEFAULT
            },
            "controller.model.hysteresis.force",
        ),
        (
            HysteresisParams {
                elements: 0,
                ..HysteresisParams::DEFAULT
            },
            "controller.model.hysteresis.elements",
        ),
        (
            HysteresisParams {
                elements: 65,
                ..HysteresisParams::DEFAULT
            },
            "controller.model.hysteresis.elements",
        ),
        (
            HysteresisParams {
                deflection: 0.0,
                ..HysteresisParams::DEFAULT
            },
            "controller.model.hysteresis.deflection",
        ),
    ] {
        let cfg = CascadeConfig {
            hysteresis: Some(h),
            ..CascadeConfig::default()
        };
        assert_eq!(field(cfg.validate()), key);
    }
    // The same settings within their ranges are accepted.
    for ok in [
        format!("{on}[controller.learning.bounds]\nfbar = [0.9, 1.1]\ncoulomb = [0.0, 5.0]\n"),
        format!("{on}forgetting_factor = 1.0\nupdate_interval = 2e-3\n"),
        format!("{on}force_map = false\nmass = true\n"),
        format!("{on}force_map = false\nfriction = false\nhysteresis = true\n"),
        "base = \"rig\"\n[controller.model.hysteresis]\nforce = 0.0\nelements = 64\n".into(),
    ] {
        if let Err(e) = ScenarioFile::from_toml(&ok) {
            panic!("{e} for\n{ok}");
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// Learning off is the paper's controller; on, it changes the run
// ---------------------------------------------------------------------------------------------------

/// A short trajectory over most of the stroke with a mean-pressure move, 6 s.
const SHORT: &str = "duration = 6.0
[trajectory]
x0 = 0.155
p_mean0 = 4e5
[[trajectory.moves]]
start = 0.5
duration = 1.0
x = 0.05
[[trajectory.moves]]
start = 2.0
duration = 1.2
x = 0.26
[[trajectory.moves]]
start = 2.5
duration = 1.0
p_mean = 4.6e5
[[trajectory.moves]]
start = 4.0
duration = 1.0
x = 0.155
";

fn run_toml(toml: &str) -> SimOutput {
    let s = ScenarioFile::from_toml(toml).unwrap_or_else(|e| panic!("{e}\n{toml}"));
    let r = Reference::from_moves(s.moves, s.sim.controller.inner_sample_time).unwrap();
    simulate(&s.sim, r).unwrap()
}

fn metric_bits(m: &Metrics) -> [u64; 5] {
    [
        m.max_abs_ex_mm,
        m.rms_ex_mm,
        m.max_abs_ep_bar,
        m.ss_abs_ex_mm,
        m.ss_abs_ep_bar,
    ]
    .map(f64::to_bits)
}

/// `[controller.learning] enabled = false` and the table absent run the same controller, bit for bit
/// (every metric and every recorded array), without learned values; with learning on the run differs and
/// `SimOutput.learned` holds what was learned and the run tracks better.
#[test]
fn learning_off_is_the_paper_controller_and_on_changes_the_run() {
    let base = format!("base = \"rig\"\n{SHORT}");
    let absent = run_toml(&base);
    let off = run_toml(&format!("{base}[controller.learning]\nenabled = false\n"));
    let on = run_toml(&format!("{base}[controller.learning]\nenabled = true\n"));
    assert_eq!(metric_bits(&off.metrics), metric_bits(&absent.metrics));
    assert_eq!(off.metrics, absent.metrics);
    for (a, b) in [
        (&off.x, &absent.x),
        (&off.valve_l, &absent.valve_l),
        (&off.valve_r, &absent.valve_r),
        (&off.f_hat, &absent.f_hat),
        (&off.p_l_des, &absent.p_l_des),
    ] {
        assert_eq!(
            a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }
    assert!(off.learned.is_none() && absent.learned.is_none());
    assert!(off.learning.is_empty());
    println!(
        "max |e_x|: off {:.3} mm, on {:.3} mm",
        off.metrics.max_abs_ex_mm, on.metrics.max_abs_ex_mm
    );
    // What a user turns it on for: on `rig` (whose force map is not the datasheet's) the run tracks better
    // already in its first seconds (measured 0.431 against 0.523 mm).
    assert!(
        on.metrics.max_abs_ex_mm < 0.9 * off.metrics.max_abs_ex_mm,
        "learning on {} mm, off {} mm",
        on.metrics.max_abs_ex_mm,
        off.metrics.max_abs_ex_mm
    );
    let learned = on.learned.expect("learned values with learning on");
    assert!(learned.counts.updates > 0, "{:?}", learned.counts);
    assert_eq!(on.learning.len(), on.t.len());
    assert_eq!(on.learning.last(), Some(&learned.values));
}

// ---------------------------------------------------------------------------------------------------
// Safe: the fault matrix with learning on
// ---------------------------------------------------------------------------------------------------

/// The default controller with learning on (its defaults).
fn learning_controller() -> CascadeConfig {
    CascadeConfig {
        learning: learning_on(),
        ..CascadeConfig::default()
    }
}

/// The estimator `cfg` starts (for its bounds).
fn estimator_of(cfg: &CascadeConfig) -> OnlineEstimator {
    let start = Model {
        axis: cfg.model.axis,
        friction: cfg.model.friction,
        hysteresis: cfg.hysteresis,
    };
    OnlineEstimator::new(
        cfg.learning,
        &start,
        cfg.inner_sample_time,
        cfg.nmpc.sample_time,
    )
    .unwrap()
}

/// Every case of the fault matrix with learning on and the supervisor on: the same rules hold (commands,
/// pressures, end stops, the outcome of each fault kind, recovery), the estimator learned in every case,
/// and every learned value at every sample is finite and within its bounds.
#[test]
fn the_fault_matrix_holds_with_learning_on() {
    let controller = learning_controller();
    let bounds = estimator_of(&controller);
    let mut failures = Vec::new();
    for c in &CASES {
        let (cfg, on) = fault_common::run(c, true, controller.clone());
        let (summary, broken) = fault_common::check(c, &cfg, &on);
        let learned = on.learned.as_ref().expect("learned values");
        println!(
            "{:20} level {} | max ex {:.2} mm, 1 s after the end {:.3} mm | {:?}",
            c.name,
            on.metrics.supervisor_level_max,
            on.metrics.max_abs_ex_mm,
            summary.error_after_mm,
            learned.counts
        );
        failures.extend(broken);
        if learned.counts.updates == 0 {
            failures.push(format!("{}: nothing learned", c.name));
        }
        for (row, t) in on.learning.iter().zip(&on.t) {
            for s in Slot::ALL {
                let v = row[s as usize];
                let [lo, hi] = bounds.bounds(s);
                if !(v.is_finite() && lo <= v && v <= hi) {
                    failures.push(format!(
                        "{}: {} = {v} at {t} s outside [{lo}, {hi}]",
                        c.name,
                        s.name()
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// A payload the model does not know (the mass +10 or +20 kg for 1 s from the middle of a move or
/// before it, no supervisor): learning may not make the run worse than the paper's controller by more
/// than 10 % of its largest |e_x| or 0.1 mm. With the first RLS clamping its estimate into the bounds
/// inside the recursion, the force map bounced between its bounds: 87.6, 8.09 and 4.48 mm here (learning
/// off: 0.71, 0.58 and 0.43 mm).
#[test]
fn learning_does_not_make_an_unknown_payload_worse() {
    for (kg, start) in [(10.0, 2.2), (10.0, 2.5), (20.0, 1.0)] {
        let fault = Fault::new("payload", None, start, start + 1.0, kg).unwrap();
        let max = |learning: LearningConfig| {
            let controller = CascadeConfig {
                learning,
                ..CascadeConfig::default()
            };
            let cfg = fault_common::sim_config(vec![fault], false, controller);
            simulate(&cfg, fault_common::reference())
                .unwrap()
                .metrics
                .max_abs_ex_mm
        };
        let (off, on) = (max(LearningConfig::OFF), max(learning_on()));
        println!("payload {kg:+} kg at {start} s: max |e_x| off {off:.3} mm, on {on:.3} mm");
        // No worse than the datasheet controller by more than 10 % or 0.1 mm (the offset cases' rule;
        // measured: 0.52 against 0.71 and 0.58 mm, 0.48 against 0.43 mm).
        assert!(
            on <= (1.1 * off).max(off + 0.1),
            "payload {kg:+} kg at {start} s: learning on {on} mm, off {off} mm"
        );
    }
}

/// Records, every inner sample, the supervisor's level and the estimator's update count.
#[derive(Default)]
struct Updates(Vec<(f64, u8, u64)>);

impl SampleSink for Updates {
    fn sample(&mut self, s: &Sample<'_>) -> pm_core::Result<()> {
        let sup = s.supervisor.expect("the supervisor runs");
        let est = sup.controller().learning().expect("learning is on");
        self.0.push((s.t, sup.level(), est.counts().updates));
        Ok(())
    }
}

/// The supervisor's hold: while it replaces a faulty sensor (level 2) the estimator takes no update,
/// though the carriage moves at speed (faults whose readings stay finite, so that only the supervisor's
/// hold keeps the replaced measurement out); it learns before and after.
#[test]
fn the_supervisor_holds_learning_during_a_sensor_fault() {
    let controller = learning_controller();
    for c in CASES.iter().filter(|c| {
        [
            "sensor_stuck x, 50 ms",
            "sensor_dropout x, 50 ms",
            "sensor_dropout p_l, 50 ms",
        ]
        .contains(&c.name)
    }) {
        let cfg: SimConfig =
            fault_matrix::scenario(&fault_common::base(controller.clone()), c, true).unwrap();
        let mut rec = Updates::default();
        simulate_with(
            &cfg,
            fault_common::reference(),
            &pm_core::cancel::Cancel::new(),
            &mut rec,
            false,
        )
        .unwrap();
        let rows = &rec.0;
        let mut at_level_2 = 0;
        for w in rows.windows(2) {
            let ((_, _, before), (t, level, now)) = (w[0], w[1]);
            if level >= 2 {
                at_level_2 += 1;
                assert_eq!(
                    now, before,
                    "{}: an update at {t} s at level {level}",
                    c.name
                );
            }
        }
        assert!(
            at_level_2 >= 10,
            "{}: {at_level_2} samples at level 2",
            c.name
        );
        let first = rows.iter().position(|r| r.1 >= 2).unwrap();
        let last = rows.iter().rposition(|r| r.1 >= 2).unwrap();
        assert!(rows[first].2 > 0, "{}: nothing learned before", c.name);
        assert!(
            rows.last().unwrap().2 > rows[last].2,
            "{}: nothing learned after",
            c.name
        );
        let fault: Fault = c.fault().unwrap();
        println!(
            "{}: level 2 over {} samples from {:.3} s (fault {:.3}..{:.3} s), updates {} -> {}",
            c.name,
            at_level_2,
            rows[first].0,
            fault.start,
            fault.end,
            rows[first].2,
            rows.last().unwrap().2
        );
    }
}
