//! Disjoint ranges of job indexes (buffered, or being flushed), looked up in
//! logarithmic time: results held for an audit or a verification come back one job at a
//! time, and a list scanned per job per hand-in made that quadratic.

use std::collections::BTreeMap;

/// Disjoint, non-adjacent ranges `start..end`, by start.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(super) struct JobRanges(BTreeMap<u64, u64>);

impl JobRanges {
    /// Adds `start..end` (disjoint from what is in), merged with its neighbours.
    pub(super) fn insert(&mut self, start: u64, end: u64) {
        if start >= end {
            return;
        }
        let (mut start, mut end) = (start, end);
        if let Some((&before, &before_end)) = self.0.range(..=start).next_back() {
            if before_end >= start {
                start = before;
                end = end.max(before_end);
                self.0.remove(&before);
            }
        }
        while let Some((&after, &after_end)) = self.0.range(start..=end).next() {
            end = end.max(after_end);
            self.0.remove(&after);
        }
        self.0.insert(start, end);
    }

    pub(super) fn contains(&self, job: u64) -> bool {
        self.0
            .range(..=job)
            .next_back()
            .is_some_and(|(_, &end)| job < end)
    }

    /// How many jobs the ranges hold.
    pub(super) fn jobs(&self) -> u64 {
        self.0.iter().map(|(s, e)| e - s).sum()
    }
}

impl Extend<(u64, u64)> for JobRanges {
    fn extend<I: IntoIterator<Item = (u64, u64)>>(&mut self, ranges: I) {
        for (start, end) in ranges {
            self.insert(start, end);
        }
    }
}

impl IntoIterator for JobRanges {
    type Item = (u64, u64);
    type IntoIter = std::collections::btree_map::IntoIter<u64, u64>;

    fn into_iter(self) -> Self::IntoIter {
        self.0.into_iter()
    }
}

#[cfg(test)]
mod tests {
    use super::JobRanges;

    #[test]
    fn ranges_merge_and_answer_like_a_list_scan() {
        let mut ranges = JobRanges::default();
        let mut list: Vec<(u64, u64)> = Vec::new();
        // A fixed scatter of single jobs and runs, in no order.
        for (i, start) in [40u64, 3, 17, 4, 90, 41, 5, 60, 18, 2, 61, 89]
            .iter()
            .enumerate()
        {
            let end = start + 1 + (i as u64 % 3);
            if list.iter().any(|&(s, e)| *start < e && s < end) {
                continue;
            }
            list.push((*start, end));
            ranges.insert(*start, end);
        }
        for job in 0..100 {
            let scanned = list.iter().any(|&(s, e)| (s..e).contains(&job));
            assert_eq!(ranges.contains(job), scanned, "job {job}");
        }
        let total: u64 = list.iter().map(|(s, e)| e - s).sum();
        assert_eq!(ranges.jobs(), total);
        let merged: Vec<(u64, u64)> = ranges.into_iter().collect();
        assert!(merged.windows(2).all(|w| w[0].1 < w[1].0), "{merged:?}");
    }
}
