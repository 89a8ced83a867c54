//! A set of job indices as a bitset (one bit per job of a sweep: 1.25 MB for the
//! 10,000,000-job limit), with the range queries leasing needs.

/// Jobs `0..len` of a sweep, each in or out.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct JobSet {
    words: Vec<u64>,
    len: u64,
    count: u64,
}

impl JobSet {
    pub fn new(len: u64) -> Self {
        JobSet {
            words: vec![0; len.div_ceil(64) as usize],
            len,
            count: 0,
        }
    }

    /// Number of jobs in the set.
    pub fn count(&self) -> u64 {
        self.count
    }

    pub fn contains(&self, job: u64) -> bool {
        job < self.len && self.words[(job / 64) as usize] >> (job % 64) & 1 == 1
    }

    /// Adds a job; returns whether it was new.
    pub fn insert(&mut self, job: u64) -> bool {
        if job >= self.len || self.contains(job) {
            return false;
        }
        self.words[(job / 64) as usize] |= 1 << (job % 64);
        self.count += 1;
        true
    }

    /// Takes a job out; returns whether it was in.
    pub fn remove(&mut self, job: u64) -> bool {
        if !self.contains(job) {
            return false;
        }
        self.words[(job / 64) as usize] &= !(1 << (job % 64));
        self.count -= 1;
        true
    }

    /// The first job at or after `from` (below `len`) that is not in the set.
    pub fn first_absent(&self, from: u64) -> Option<u64> {
        let mut job = from;
        while job < self.len {
            let word = self.words[(job / 64) as usize] >> (job % 64);
            if word == u64::MAX >> (job % 64) {
                job = (job / 64 + 1) * 64;
                continue;
            }
            let here = job + u64::from((!word).trailing_zeros());
            return (here < self.len).then_some(here);
        }
        None
    }

    /// The end of the run of absent jobs that starts at `from`, at most `limit`.
    pub fn absent_run_end(&self, from: u64, limit: u64) -> u64 {
        let limit = limit.min(self.len);
        let mut job = from;
        while job < limit {
            if self.contains(job) {
                return job;
            }
            job += 1;
        }
        limit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_absent_jobs_and_runs() {
        let mut set = JobSet::new(200);
        for job in (0..130).chain([140, 141]) {
            set.insert(job);
        }
        assert!(!set.insert(3), "already in");
        assert_eq!(set.count(), 132);
        assert_eq!(set.first_absent(0), Some(130));
        assert_eq!(set.first_absent(140), Some(142));
        assert_eq!(set.absent_run_end(130, 1000), 140);
        assert_eq!(set.absent_run_end(142, 150), 150);
        assert_eq!(set.absent_run_end(142, 1000), 200);
        let full = {
            let mut s = JobSet::new(64);
            (0..64).for_each(|j| {
                s.insert(j);
            });
            s
        };
        assert_eq!(full.first_absent(0), None);
    }
}
