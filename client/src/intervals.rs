//! Confidence intervals for `tactbench results`: Wilson score intervals for rates, and
//! percentile bootstrap intervals for medians and means.
//!
//! The bootstrap is seeded and the same on every machine: SplitMix64 from the seed, each
//! statistic starting the stream afresh, and each resampled index the high 64 bits of
//! `draw · n`. `tests/python/test_results_ci.py` replays the stream on its own and checks
//! the Wilson intervals with SciPy. Percentiles interpolate linearly between order
//! statistics, as NumPy's default does.

/// How intervals are computed: their level, the bootstrap's resamples and seed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uncertainty {
    /// The confidence level, in (0, 1).
    pub level: f64,
    pub resamples: usize,
    pub seed: u64,
}

impl Default for Uncertainty {
    fn default() -> Self {
        Uncertainty {
            level: 0.95,
            resamples: 2_000,
            seed: 1,
        }
    }
}

/// The standard normal density.
fn density(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Φ(x) − ½ for x ≥ 0, by Simpson's rule on 4,000 intervals (error far below 1e-12 for
/// the x a level can ask, |x| < 9).
fn half_mass(x: f64) -> f64 {
    const STEPS: usize = 4_000;
    let h = x / STEPS as f64;
    let inner: f64 = (1..STEPS)
        .map(|i| density(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    h / 3.0 * (density(0.0) + inner + density(x))
}

/// P(Z > x) for x ≥ 0, integrated directly (not as 1 − Φ, which loses the small
/// p-values to cancellation): Simpson's rule on [x, x + 12], beyond which the mass is
/// below 1e-30 of what is kept.
pub fn normal_upper_tail(x: f64) -> f64 {
    const STEPS: usize = 8_000;
    let h = 12.0 / STEPS as f64;
    let inner: f64 = (1..STEPS)
        .map(|i| density(x + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    h / 3.0 * (density(x) + inner + density(x + 12.0))
}

/// The two-sided normal quantile of a level: the z with P(|Z| ≤ z) = `level` (1.96 for
/// 0.95), by bisection.
pub fn z_for(level: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 9.0f64);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if 2.0 * half_mass(mid) < level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The Wilson score interval of `successes` out of `n` (as proportions), `None` for n = 0.
pub fn wilson(successes: u64, n: u64, z: f64) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let (k, n) = (successes as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denominator = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denominator;
    let half = z / denominator * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// SplitMix64 (Steele, Lea & Flood 2014): a 64-bit state stepped by a constant, mixed.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// An index below `n`: the high half of `draw · n`.
    fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next()) * n as u128) >> 64) as usize
    }
}

/// What a bootstrap estimates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Statistic {
    Median,
    Mean,
}

impl Statistic {
    /// The statistic of `values` (reordered in place), `None` when empty.
    pub fn of(self, values: &mut [f64]) -> Option<f64> {
        if values.is_empty() {
            return None;
        }
        Some(match self {
            Statistic::Mean => values.iter().sum::<f64>() / values.len() as f64,
            Statistic::Median => median(values),
        })
    }
}

/// The median of a non-empty slice (the mean of the two middle values when even).
fn median(values: &mut [f64]) -> f64 {
    let n = values.len();
    let (_, &mut upper, _) = values.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        return upper;
    }
    let lower = values[..n / 2]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    0.5 * (lower + upper)
}

/// The `q`-quantile (0..=1) of sorted values, interpolating linearly between ranks.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let position = q * (sorted.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = (below + 1).min(sorted.len() - 1);
    let fraction = position - below as f64;
    sorted[below] + (sorted[above] - sorted[below]) * fraction
}

/// The percentile bootstrap interval of `statistic` over `values`: `resamples` samples of
/// `values.len()` drawn with replacement, the statistic of each, and their quantiles at
/// (1 − level)/2 and (1 + level)/2. `None` for no values.
pub fn bootstrap(values: &[f64], statistic: Statistic, how: &Uncertainty) -> Option<(f64, f64)> {
    if values.is_empty() || how.resamples == 0 {
        return None;
    }
    let mut draws = SplitMix64(how.seed);
    let mut sample = vec![0.0; values.len()];
    let mut estimates: Vec<f64> = (0..how.resamples)
        .map(|_| {
            for slot in sample.iter_mut() {
                *slot = values[draws.below(values.len())];
            }
            statistic.of(&mut sample).unwrap_or(f64::NAN)
        })
        .collect();
    estimates.sort_by(f64::total_cmp);
    let tail = (1.0 - how.level) / 2.0;
    Some((quantile(&estimates, tail), quantile(&estimates, 1.0 - tail)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_quantiles_of_common_levels() {
        // Values from any normal table (to the digits printed there).
        assert!((z_for(0.95) - 1.959_963_984_540_054).abs() < 1e-9);
        assert!((z_for(0.99) - 2.575_829_303_548_901).abs() < 1e-9);
        assert!((z_for(0.90) - 1.644_853_626_951_472_2).abs() < 1e-9);
    }

    #[test]
    fn the_upper_tail_of_the_normal() {
        // 1 − Φ(1.96) = 0.0249979, 1 − Φ(0) = ½, 1 − Φ(6) = 9.8659e-10.
        assert!((normal_upper_tail(1.959_963_984_540_054) - 0.025).abs() < 1e-9);
        assert!((normal_upper_tail(0.0) - 0.5).abs() < 1e-12);
        assert!((normal_upper_tail(6.0) / 9.865_876_450_376_946e-10 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn wilson_of_eight_in_ten_by_hand() {
        // p = 0.8, n = 10, z = 1.96: centre 0.71675, half-width 0.22658.
        let (lo, hi) = wilson(8, 10, z_for(0.95)).unwrap();
        assert!(
            (lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4,
            "{lo} {hi}"
        );
        assert_eq!(wilson(0, 10, 1.96).unwrap().0, 0.0);
        assert_eq!(wilson(10, 10, 1.96).unwrap().1, 1.0);
        assert_eq!(wilson(0, 0, 1.96), None);
    }

    #[test]
    fn splitmix_gives_its_published_first_outputs() {
        // The reference outputs for seed 1234567 (Vigna's splitmix64.c).
        let mut r = SplitMix64(1_234_567);
        let first: Vec<u64> = (0..3).map(|_| r.next()).collect();
        assert_eq!(
            first,
            [
                6_457_827_717_110_365_317,
                3_203_168_211_198_807_973,
                9_817_491_932_198_370_423
            ]
        );
    }

    #[test]
    fn medians_and_quantiles_as_numpy_takes_them() {
        assert_eq!(Statistic::Median.of(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(Statistic::Median.of(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(Statistic::Mean.of(&mut []), None);
        // numpy.percentile([1, 2, 3, 4], 25) = 1.75.
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.25), 1.75);
    }

    #[test]
    fn the_bootstrap_is_seeded_and_brackets_its_estimate() {
        let values: Vec<f64> = (0..200).map(|i| f64::from(i % 17) * 0.5).collect();
        let how = Uncertainty::default();
        let once = bootstrap(&values, Statistic::Mean, &how).unwrap();
        assert_eq!(once, bootstrap(&values, Statistic::Mean, &how).unwrap());
        let mean = Statistic::Mean.of(&mut values.clone()).unwrap();
        assert!(once.0 < mean && mean < once.1, "{once:?} around {mean}");
        let other = Uncertainty { seed: 2, ..how };
        assert_ne!(once, bootstrap(&values, Statistic::Mean, &other).unwrap());
        // A constant sample has a point interval.
        assert_eq!(
            bootstrap(&[3.0; 9], Statistic::Median, &how),
            Some((3.0, 3.0))
        );
    }
}
