//! Portable seeded randomness: ChaCha8 streams and exact integer draws.
//!
//! Every draw goes through integer arithmetic on `next_u64`, so a seed gives the same
//! numbers on every machine, compiler and thread count.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

pub type Rng = ChaCha8Rng;

/// The generator for a 64-bit seed.
pub fn seeded(seed: u64) -> Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A uniform integer in `0..n` (n > 0), without modulo bias (Lemire's method).
pub fn below(rng: &mut Rng, n: u64) -> u64 {
    assert!(n > 0, "below(0)");
    let threshold = n.wrapping_neg() % n;
    loop {
        let wide = u128::from(rng.next_u64()) * u128::from(n);
        if (wide as u64) >= threshold {
            return (wide >> 64) as u64;
        }
    }
}

/// True with probability `p` (0 ≤ p ≤ 1), decided by comparing a 64-bit draw with
/// `p · 2^64` rounded down.
pub fn chance(rng: &mut Rng, p: f64) -> bool {
    if p >= 1.0 {
        return true;
    }
    let threshold = (p * 18_446_744_073_709_551_616.0) as u64;
    rng.next_u64() < threshold
}

/// A derived 64-bit seed: SplitMix64's finaliser applied to `seed` mixed with `tag`.
pub fn derive(seed: u64, tag: u64) -> u64 {
    let mut z = seed ^ tag.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a 64 of a string (stable across machines, used to derive per-planner seeds).
pub fn hash_str(text: &str) -> u64 {
    fnv1a(0xcbf2_9ce4_8422_2325, text.as_bytes())
}

/// Continues an FNV-1a 64 hash over more bytes.
pub fn fnv1a(mut hash: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01B3);
    }
    hash
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_pinned_for_a_seed() {
        let mut rng = seeded(42);
        let draws: Vec<u64> = (0..4).map(|_| below(&mut rng, 100)).collect();
        let mut again = seeded(42);
        let repeat: Vec<u64> = (0..4).map(|_| below(&mut again, 100)).collect();
        assert_eq!(draws, repeat);
        assert!(draws.iter().all(|&d| d < 100));
    }

    #[test]
    fn chance_extremes() {
        let mut rng = seeded(1);
        assert!((0..100).all(|_| !chance(&mut rng, 0.0)));
        assert!((0..100).all(|_| chance(&mut rng, 1.0)));
        let hits = (0..10_000).filter(|_| chance(&mut rng, 0.3)).count();
        assert!((2_700..3_300).contains(&hits), "{hits}");
    }
}
