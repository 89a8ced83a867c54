//! Paired tests for `tactbench compare`: Wilcoxon's signed-rank test on the move
//! differences of the jobs both planners solved, and McNemar's test on which of them
//! reached the goal.
//!
//! - Wilcoxon: zero differences dropped (Wilcoxon's own rule), ranks of |d| with ties
//!   averaged, W+ the sum of the positive differences' ranks, and the normal
//!   approximation with the tie correction, no continuity correction (SciPy's
//!   `wilcoxon(..., method="approx")`). Two-sided.
//! - McNemar: the exact binomial form, two-sided: of the b + c discordant jobs, b where
//!   only A reached, p = min(1, 2 · P(X ≤ min(b, c))) for X ~ Binomial(b + c, ½).
//!
//! Without a difference to test (no nonzero difference, no discordant job) p is 1.

use crate::intervals::normal_upper_tail;

/// Wilcoxon's signed-rank test: W+ and the two-sided p-value.
pub fn wilcoxon(differences: &[f64]) -> (f64, f64) {
    let mut nonzero: Vec<f64> = differences.iter().copied().filter(|d| *d != 0.0).collect();
    let n = nonzero.len();
    if n == 0 {
        return (0.0, 1.0);
    }
    nonzero.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let (mut w_plus, mut ties) = (0.0, 0.0);
    let mut start = 0;
    while start < n {
        let mut end = start;
        while end + 1 < n && nonzero[end + 1].abs() == nonzero[start].abs() {
            end += 1;
        }
        // Ranks start..=end (1-based: start + 1 ..= end + 1), averaged.
        let rank = (start + end) as f64 / 2.0 + 1.0;
        let size = (end - start + 1) as f64;
        ties += size * size * size - size;
        w_plus += rank * nonzero[start..=end].iter().filter(|d| **d > 0.0).count() as f64;
        start = end + 1;
    }
    let n = n as f64;
    let mean = n * (n + 1.0) / 4.0;
    let variance = n * (n + 1.0) * (2.0 * n + 1.0) / 24.0 - ties / 48.0;
    if variance <= 0.0 {
        return (w_plus, 1.0);
    }
    let z = (w_plus - mean) / variance.sqrt();
    (w_plus, (2.0 * normal_upper_tail(z.abs())).min(1.0))
}

/// McNemar's exact test: `only_a` jobs reached by A alone, `only_b` by B alone.
pub fn mcnemar(only_a: u64, only_b: u64) -> f64 {
    let n = only_a + only_b;
    if n == 0 {
        return 1.0;
    }
    let k = only_a.min(only_b);
    // P(X ≤ k), term by term in logarithms (n may be large).
    let ln_half_n = n as f64 * 0.5f64.ln();
    let mut ln_choose = 0.0; // ln C(n, 0)
    let mut tail = 0.0;
    for i in 0..=k {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        tail += (ln_choose + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilcoxon_by_hand() {
        // d = 1, −2, 3, 4 (a zero dropped): ranks 1, 2, 3, 4, W+ = 8, mean 5,
        // variance 4·5·9/24 = 7.5: z = 3/√7.5 = 1.0954, p = 0.27332.
        let (w, p) = wilcoxon(&[1.0, -2.0, 0.0, 3.0, 4.0]);
        assert_eq!(w, 8.0);
        assert!((p - 0.273_322).abs() < 1e-5, "{p}");
        // Ties: |d| = 1, 1, 2 get ranks 1.5, 1.5, 3; all positive: W+ = 6.
        assert_eq!(wilcoxon(&[1.0, 1.0, 2.0]).0, 6.0);
        assert_eq!(wilcoxon(&[0.0, 0.0]), (0.0, 1.0));
    }

    #[test]
    fn mcnemar_by_hand() {
        // b = 0, c = 5: 2 · (½)^5 = 0.0625; b = c: p = 1; b = 1, c = 9: 2 · 11/1024.
        assert!((mcnemar(0, 5) - 0.0625).abs() < 1e-12);
        assert_eq!(mcnemar(4, 4), 1.0);
        assert!((mcnemar(1, 9) - 22.0 / 1024.0).abs() < 1e-12);
        assert_eq!(mcnemar(0, 0), 1.0);
        assert!(mcnemar(0, 5_000) < 1e-300 || mcnemar(0, 5_000) == 0.0);
    }
}
