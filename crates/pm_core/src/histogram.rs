//! A fixed, log-binned histogram of durations, for the timing percentiles of `simulate` and the runner
//! without storing every sample (memory independent of the run's length).

/// Bins per decade of the timing histogram: quantiles are exact to within 1.8 % (half a bin).
const BINS_PER_DECADE: f64 = 64.0;
/// Decades covered, from 1 ns.
const DECADES: usize = 10;

/// Number of bins of [`Histogram`].
pub(crate) const BINS: usize = DECADES * BINS_PER_DECADE as usize + 1;

/// The bin of a duration of `ns` nanoseconds (bin 0 holds 0 ns, the last one everything above 10 s).
#[inline]
pub(crate) fn bin_of(ns: u64) -> usize {
    let i = if ns == 0 {
        0
    } else {
        ((ns as f64).log10() * BINS_PER_DECADE).floor() as usize + 1
    };
    i.min(BINS - 1)
}

/// A fixed log-binned histogram of durations in ns, for percentiles without storing every sample.
#[derive(Debug, Clone)]
pub struct Histogram {
    bins: Box<[u64]>,
    n: u64,
    max: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram (its bins are allocated here, once).
    pub fn new() -> Self {
        Histogram {
            bins: vec![0; BINS].into_boxed_slice(),
            n: 0,
            max: 0,
        }
    }

    /// Adds one duration, ns.
    #[inline]
    pub fn add(&mut self, ns: u64) {
        self.bins[bin_of(ns)] += 1;
        self.n += 1;
        self.max = self.max.max(ns);
    }

    /// How many values were added.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// A histogram from bin counts taken elsewhere (the runner's lock-free histograms), `max` in ns.
    pub(crate) fn from_counts(counts: impl Iterator<Item = u64>, max: u64) -> Self {
        let mut h = Histogram::new();
        for (b, c) in h.bins.iter_mut().zip(counts) {
            *b = c;
        }
        h.n = h.bins.iter().sum();
        h.max = max;
        h
    }

    /// The `q`-quantile (0..=1), ns: the geometric middle of its bin (NaN if empty).
    pub fn quantile(&self, q: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let rank = ((self.n - 1) as f64 * q.clamp(0.0, 1.0)).round() as u64;
        let mut seen = 0;
        for (i, &c) in self.bins.iter().enumerate() {
            seen += c;
            if seen > rank {
                if i == 0 {
                    return 0.0;
                }
                let mid = 10f64.powf((i as f64 - 0.5) / BINS_PER_DECADE);
                return mid.min(self.max as f64);
            }
        }
        self.max as f64
    }

    /// The longest duration added, ns (exact).
    pub fn max(&self) -> f64 {
        self.max as f64
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn histogram_quantiles_are_within_half_a_bin() {
        let mut h = Histogram::new();
        for ns in 1..=10_000u64 {
            h.add(ns);
        }
        for (q, exact) in [(0.5, 5000.0), (0.99, 9900.0)] {
            let got = h.quantile(q);
            assert!((got / exact - 1.0).abs() < 0.02, "q {q}: {got} vs {exact}");
        }
        assert_eq!(h.max(), 10_000.0);
        assert!(Histogram::new().quantile(0.5).is_nan());
    }
}
