//! A fixed-size bitset, the storage of occupancy and of "seen"/"visited" marks.

/// Fixed-length set of bits, all clear on creation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BitSet {
    words: Vec<u64>,
    len: usize,
}

impl BitSet {
    pub fn new(len: usize) -> Self {
        BitSet {
            words: vec![0; len.div_ceil(64)],
            len,
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    #[inline]
    pub fn get(&self, index: usize) -> bool {
        self.words[index >> 6] >> (index & 63) & 1 == 1
    }

    #[inline]
    pub fn set(&mut self, index: usize, value: bool) {
        let mask = 1u64 << (index & 63);
        if value {
            self.words[index >> 6] |= mask;
        } else {
            self.words[index >> 6] &= !mask;
        }
    }

    /// Sets the bit and tells whether it was clear before.
    #[inline]
    pub fn insert(&mut self, index: usize) -> bool {
        let word = &mut self.words[index >> 6];
        let mask = 1u64 << (index & 63);
        let was_clear = *word & mask == 0;
        *word |= mask;
        was_clear
    }

    pub fn count_ones(&self) -> u64 {
        self.words.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// Indices of the set bits, ascending.
    pub fn ones(&self) -> impl Iterator<Item = usize> + '_ {
        self.words.iter().enumerate().flat_map(|(w, &word)| {
            let mut bits = word;
            std::iter::from_fn(move || {
                if bits == 0 {
                    return None;
                }
                let bit = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                Some(w * 64 + bit)
            })
        })
    }

    /// The backing words (bit `i` is bit `i % 64` of word `i / 64`; bits past `len` are
    /// clear).
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// The backing words, for word-parallel updates. Callers keep the bits past `len`
    /// clear.
    pub fn words_mut(&mut self) -> &mut [u64] {
        &mut self.words
    }

    /// Sets every bit of `start..end`.
    pub fn set_range(&mut self, start: usize, end: usize) {
        debug_assert!(start <= end && end <= self.len);
        if start == end {
            return;
        }
        let (first, last) = (start >> 6, (end - 1) >> 6);
        let head = !0u64 << (start & 63);
        let tail = !0u64 >> (63 - ((end - 1) & 63));
        if first == last {
            self.words[first] |= head & tail;
            return;
        }
        self.words[first] |= head;
        for word in &mut self.words[first + 1..last] {
            *word = !0;
        }
        self.words[last] |= tail;
    }

    /// Mask of the valid bits of the last word (all ones when `len` is a multiple of 64).
    pub fn tail_mask(&self) -> u64 {
        match self.len & 63 {
            0 => !0,
            r => (1u64 << r) - 1,
        }
    }

    /// Number of bits set in both `self` and `other` (same length).
    pub fn count_and(&self, other: &BitSet) -> u64 {
        debug_assert_eq!(self.len, other.len);
        self.words
            .iter()
            .zip(&other.words)
            .map(|(a, b)| u64::from((a & b).count_ones()))
            .sum()
    }

    /// `self |= other` shifted by `shift` bits towards higher indices (negative: lower).
    /// Bits shifted past either end are dropped.
    pub fn or_shifted(&mut self, other: &BitSet, shift: isize) {
        debug_assert_eq!(self.len, other.len);
        or_shifted_words(&mut self.words, &other.words, shift);
        let tail = self.tail_mask();
        if let Some(last) = self.words.last_mut() {
            *last &= tail;
        }
    }
}

/// `dst |= src` shifted by `shift` bits (positive: towards higher indices), over words of
/// equal length; bits shifted past either end are dropped.
pub fn or_shifted_words(dst: &mut [u64], src: &[u64], shift: isize) {
    let n = dst.len();
    let q = shift.unsigned_abs() / 64;
    let r = (shift.unsigned_abs() % 64) as u32;
    if q >= n {
        return;
    }
    if shift >= 0 {
        // dst[t] gets src[t-q] << r and src[t-q-1] >> (64-r).
        let (targets, sources) = (&mut dst[q..], &src[..n - q]);
        if r == 0 {
            targets.iter_mut().zip(sources).for_each(|(t, s)| *t |= s);
            return;
        }
        targets[0] |= sources[0] << r;
        for (t, pair) in targets[1..].iter_mut().zip(sources.windows(2)) {
            *t |= (pair[1] << r) | (pair[0] >> (64 - r));
        }
    } else {
        // dst[t] gets src[t+q] >> r and src[t+q+1] << (64-r).
        let (targets, sources) = (&mut dst[..n - q], &src[q..]);
        if r == 0 {
            targets.iter_mut().zip(sources).for_each(|(t, s)| *t |= s);
            return;
        }
        let last = targets.len() - 1;
        for (t, pair) in targets[..last].iter_mut().zip(sources.windows(2)) {
            *t |= (pair[0] >> r) | (pair[1] << (64 - r));
        }
        targets[last] |= sources[last] >> r;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_get_insert_and_iterate() {
        let mut bits = BitSet::new(130);
        assert!(bits.insert(3));
        assert!(!bits.insert(3));
        bits.set(129, true);
        bits.set(64, true);
        bits.set(64, false);
        assert!(bits.get(129) && !bits.get(64));
        assert_eq!(bits.ones().collect::<Vec<_>>(), vec![3, 129]);
        assert_eq!(bits.count_ones(), 2);
    }

    #[test]
    fn shifted_or_matches_bit_by_bit_shifts() {
        for len in [1usize, 63, 64, 65, 200] {
            let mut src = BitSet::new(len);
            for i in (0..len).filter(|i| i % 3 == 0 || i % 7 == 1) {
                src.set(i, true);
            }
            for shift in [-130isize, -64, -65, -1, 0, 1, 5, 64, 70, 199, 250] {
                let mut got = BitSet::new(len);
                got.set(0, len > 1);
                let mut want = got.clone();
                got.or_shifted(&src, shift);
                for i in src.ones() {
                    let j = i as isize + shift;
                    if (0..len as isize).contains(&j) {
                        want.set(j as usize, true);
                    }
                }
                assert_eq!(got, want, "len {len} shift {shift}");
            }
        }
    }

    #[test]
    fn ranges_and_counts() {
        let mut bits = BitSet::new(300);
        bits.set_range(5, 5);
        bits.set_range(60, 200);
        bits.set_range(3, 4);
        assert_eq!(bits.count_ones(), 141);
        assert!(bits.get(3) && !bits.get(4) && bits.get(60) && bits.get(199) && !bits.get(200));
        let mut other = BitSet::new(300);
        other.set_range(190, 300);
        assert_eq!(bits.count_and(&other), 10);
    }
}
