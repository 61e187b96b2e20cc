//! The RLS of online learning (`pm_core::learning::Rls`, information form): exact on noiseless data, no
//! covariance wind-up without excitation (every direction's variance at most the prior's), a covariance
//! positive definite over 10^6 updates with random regressors, the estimate inside its bounds at every
//! update, an outlier refused (and a lasting change learned), non-finite input refused.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod learning_common;

use pm_core::learning::{Gates, Rls, Update, N_MAX};

use learning_common::Rng;

const OPEN: Gates = Gates {
    min_information: 0.0,
    residual_gate: 1e6,
};

fn padded(v: &[f64]) -> [f64; N_MAX] {
    let mut out = [0.0; N_MAX];
    out[..v.len()].copy_from_slice(v);
    out
}

fn unbounded(n: usize, lambda: f64) -> Rls {
    Rls::new(
        n,
        &[0.0; N_MAX],
        &[-1e9; N_MAX],
        &[1e9; N_MAX],
        &[lambda; N_MAX],
    )
}

fn random_phi(rng: &mut Rng, n: usize, amplitude: f64) -> [f64; N_MAX] {
    let mut phi = [0.0; N_MAX];
    for p in phi.iter_mut().take(n) {
        *p = rng.uniform(-amplitude, amplitude);
    }
    phi
}

/// The largest `v^T P v / v^T v` over the unit vectors and `trials` random directions.
fn largest_variance(rls: &Rls, rng: &mut Rng, trials: usize) -> f64 {
    let n = rls.len();
    let p = rls.covariance();
    let quad = |v: &[f64; N_MAX]| -> f64 {
        let norm: f64 = v[..n].iter().map(|a| a * a).sum();
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                s += v[i] * p[i][j] * v[j];
            }
        }
        s / norm
    };
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let mut e = [0.0; N_MAX];
        e[i] = 1.0;
        worst = worst.max(quad(&e));
    }
    for _ in 0..trials {
        worst = worst.max(quad(&random_phi(rng, n, 1.0)));
    }
    worst
}

/// From noiseless samples the RLS recovers the parameters. Forgetting toward the prior keeps the
/// prior's information (the identity) beside the samples' (`E[phi phi^T] / (1 - lambda)`, here 1.7e5):
/// the estimate is the parameters to within that ratio.
#[test]
fn noiseless_data_give_the_parameters() {
    let truth = [1.5, -0.7, 0.3, 2.0, -4.0];
    let n = truth.len();
    let mut rls = unbounded(n, 0.98);
    let mut rng = Rng(7);
    for _ in 0..2000 {
        let phi = random_phi(&mut rng, n, 100.0);
        let y: f64 = (0..n).map(|i| phi[i] * truth[i]).sum();
        assert_eq!(rls.update(&phi, y, OPEN), Update::Taken);
    }
    for (got, want) in rls.theta().iter().zip(&truth) {
        assert!((got - want).abs() < 1e-4 * want.abs(), "{:?}", rls.theta());
    }
}

/// 60 s of updates (every 5 ms) that excite one direction only, with the learning's forgetting and a
/// ten-times faster one on a parameter: no direction's variance ever exceeds the prior's (1), and the
/// unexcited parameters keep it.
#[test]
fn no_wind_up_without_excitation() {
    let n = 8;
    let mut lambda = [0.9999; N_MAX];
    lambda[n - 1] = 0.9995;
    let mut rls = Rls::new(n, &[0.0; N_MAX], &[-1e9; N_MAX], &[1e9; N_MAX], &lambda);
    let mut rng = Rng(3);
    let phi = padded(&[3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    for k in 0..12_000 {
        assert_eq!(rls.update(&phi, 0.1, OPEN), Update::Taken);
        if k % 1000 == 0 {
            let worst = largest_variance(&rls, &mut rng, 64);
            assert!(
                worst <= 1.0 + 1e-12,
                "variance {worst} above the prior's at {k}"
            );
        }
    }
    for i in 1..n {
        assert!(
            (rls.variance(i) - 1.0).abs() < 1e-12,
            "{i}: {}",
            rls.variance(i)
        );
    }
    assert!(rls.variance(0) < 1e-3);
    // And after a run of rich excitation followed by none: still bounded, never above the prior.
    for _ in 0..2000 {
        let phi = random_phi(&mut rng, n, 5.0);
        rls.update(&phi, 0.0, OPEN);
    }
    for _ in 0..12_000 {
        rls.update(&phi, 0.1, OPEN);
    }
    assert!(largest_variance(&rls, &mut rng, 256) <= 1.0 + 1e-12);
}

/// 10^6 updates with random regressors of amplitudes from 1e-6 to 1e6 and forgetting: every update is
/// taken, and the covariance stays positive definite with each variance in (0, 1].
#[test]
fn the_covariance_stays_positive_definite_over_a_million_updates() {
    let n = 4;
    let mut rls = unbounded(n, 0.999);
    let mut rng = Rng(11);
    for k in 0..1_000_000u32 {
        let amplitude = 10f64.powf(rng.uniform(-6.0, 6.0));
        let phi = random_phi(&mut rng, n, amplitude);
        let y = rng.uniform(-1.0, 1.0) * amplitude;
        assert_eq!(rls.update(&phi, y, OPEN), Update::Taken, "update {k}");
        if k % 50_000 == 0 {
            for i in 0..n {
                let v = rls.variance(i);
                assert!(v > 0.0 && v <= 1.0 + 1e-12, "variance {i} = {v} at {k}");
            }
            // Positive definite: v^T P v > 0 along random directions.
            let p = rls.covariance();
            for _ in 0..16 {
                let v = random_phi(&mut rng, n, 1.0);
                let q: f64 = (0..n)
                    .map(|i| (0..n).map(|j| v[i] * p[i][j] * v[j]).sum::<f64>())
                    .sum();
                assert!(q > 0.0, "v^T P v = {q} at {k}");
            }
        }
    }
}

/// Data whose least-squares fit lies outside the bounds: the estimate is inside them after every update,
/// the members whose fit is beyond a bound at it.
#[test]
fn the_estimate_is_inside_its_bounds_at_every_update() {
    let truth = [3.0, -2.0, 0.5];
    let (lo, hi) = ([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]);
    let mut rls = Rls::new(
        3,
        &[0.0; N_MAX],
        &padded(&lo),
        &padded(&hi),
        &[0.999; N_MAX],
    );
    let mut rng = Rng(5);
    for _ in 0..5000 {
        let phi = random_phi(&mut rng, 3, 1.0);
        let y: f64 = (0..3).map(|i| phi[i] * truth[i]).sum();
        rls.update(&phi, y, OPEN);
        for (i, t) in rls.theta().iter().enumerate() {
            assert!(*t >= lo[i] && *t <= hi[i], "{:?}", rls.theta());
        }
    }
    let th = rls.theta();
    assert!(
        (th[0] - 1.0).abs() < 1e-9 && (th[1] + 1.0).abs() < 1e-9,
        "{th:?}"
    );
    assert!(th[2] > -1.0 && th[2] < 1.0, "{th:?}");
}

/// Converged on noisy data, one sample off by 50 noise deviations is refused and changes no estimate;
/// a lasting shift of the data is learned after a few samples (the noise level follows it).
#[test]
fn an_outlier_is_refused_and_a_lasting_change_learned() {
    let gates = Gates {
        min_information: 0.0,
        residual_gate: 5.0,
    };
    let mut rls = unbounded(2, 0.99);
    let mut rng = Rng(9);
    let noise = 0.1;
    for _ in 0..3000 {
        let phi = padded(&[rng.uniform(-1.0, 1.0), 1.0]);
        let y = 2.0 * phi[0] + 1.0 + rng.uniform(-noise, noise) * 3f64.sqrt();
        rls.update(&phi, y, gates);
    }
    let before = rls;
    let phi = padded(&[0.3, 1.0]);
    assert_eq!(
        rls.update(&phi, 0.6 + 1.0 + 50.0 * noise, gates),
        Update::Outlier
    );
    assert_eq!(rls.theta(), before.theta());
    // A lasting shift of the intercept from 1 to 3: learned.
    let mut taken = 0;
    for _ in 0..2000 {
        let phi = padded(&[rng.uniform(-1.0, 1.0), 1.0]);
        let y = 2.0 * phi[0] + 3.0 + rng.uniform(-noise, noise) * 3f64.sqrt();
        if rls.update(&phi, y, gates) == Update::Taken {
            taken += 1;
        }
    }
    assert!(taken > 1500, "{taken}");
    assert!((rls.theta()[1] - 3.0).abs() < 0.05, "{:?}", rls.theta());
}

/// A sample that carries less information than asked for is skipped; non-finite input is refused; neither
/// changes anything.
#[test]
fn uninformative_and_non_finite_samples_change_nothing() {
    let mut rls = unbounded(3, 0.99);
    let mut rng = Rng(1);
    for _ in 0..500 {
        let phi = random_phi(&mut rng, 3, 1.0);
        rls.update(&phi, 1.0, OPEN);
    }
    let before = rls;
    let strict = Gates {
        min_information: 0.5,
        residual_gate: 1e6,
    };
    assert_eq!(
        rls.update(&padded(&[0.1, 0.1, 0.1]), 1.0, strict),
        Update::Uninformative
    );
    assert_eq!(rls, before);
    for bad in [f64::NAN, f64::INFINITY] {
        assert_eq!(
            rls.update(&padded(&[bad, 0.0, 1.0]), 1.0, OPEN),
            Update::Rejected
        );
        assert_eq!(
            rls.update(&padded(&[1.0, 0.0, 1.0]), bad, OPEN),
            Update::Rejected
        );
        assert_eq!(rls, before);
    }
}
