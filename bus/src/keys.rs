//! The key space (see `schemas/PROTOCOL.md`). Everything lives under a prefix (default
//! `tactbench`) so deployments and tests never cross.

/// Key expressions under one prefix.
#[derive(Clone, Debug)]
pub struct Keys {
    prefix: String,
}

impl Keys {
    pub fn new(prefix: &str) -> Self {
        Keys {
            prefix: prefix.trim_end_matches('/').to_string(),
        }
    }

    fn key(&self, rest: &str) -> String {
        format!("{}/{rest}", self.prefix)
    }

    /// Where worker `worker` asks for jobs (its name is part of the key, so access
    /// control can tie it to a user).
    pub fn jobs_next(&self, worker: &str) -> String {
        self.key(&format!("jobs/next/{worker}"))
    }

    /// Queryable (coordinator): every worker's job requests.
    pub fn jobs_next_any(&self) -> String {
        self.key("jobs/next/*")
    }

    /// Where worker `worker` renews the leases it holds.
    pub fn jobs_renew(&self, worker: &str) -> String {
        self.key(&format!("jobs/renew/{worker}"))
    }

    /// Queryable (coordinator): every worker's renewals.
    pub fn jobs_renew_any(&self) -> String {
        self.key("jobs/renew/*")
    }

    /// Where worker `worker` hands in results; the reply is the ack.
    pub fn results_submit(&self, worker: &str) -> String {
        self.key(&format!("results/submit/{worker}"))
    }

    /// Queryable (coordinator): every worker's hand-ins.
    pub fn results_submit_any(&self) -> String {
        self.key("results/submit/*")
    }

    /// The worker named by the last chunk of a `jobs/next/*`, `jobs/renew/*` or
    /// `results/submit/*` key.
    pub fn worker_of<'a>(&self, key: &'a str) -> Option<&'a str> {
        let rest = key.strip_prefix(&self.prefix)?.strip_prefix('/')?;
        rest.strip_prefix("jobs/next/")
            .or_else(|| rest.strip_prefix("jobs/renew/"))
            .or_else(|| rest.strip_prefix("results/submit/"))
            .filter(|w| !w.is_empty() && !w.contains('/'))
    }

    /// Where client `user` submits sweeps (the name is part of the key, so access control
    /// ties it to a user, and the coordinator records who submitted).
    pub fn sweeps_submit(&self, user: &str) -> String {
        self.key(&format!("sweeps/submit/{user}"))
    }

    /// Queryable (coordinator): every client's submits.
    pub fn sweeps_submit_any(&self) -> String {
        self.key("sweeps/submit/*")
    }

    /// Queryable (coordinator): workers fetch the text of a sweep named by a lease.
    pub fn sweeps_text(&self) -> String {
        self.key("sweeps/text")
    }

    /// Queryable (coordinator): the text of a map, by SHA-256 (a [`MapRequest`]).
    ///
    /// [`MapRequest`]: tactbench_schemas::messages::MapRequest
    pub fn maps(&self) -> String {
        self.key("maps")
    }

    pub fn sweeps_status(&self) -> String {
        self.key("sweeps/status")
    }

    /// Where client `user` cancels sweeps (its own; an admin's, any).
    pub fn sweeps_cancel(&self, user: &str) -> String {
        self.key(&format!("sweeps/cancel/{user}"))
    }

    /// Queryable (coordinator): every client's cancels.
    pub fn sweeps_cancel_any(&self) -> String {
        self.key("sweeps/cancel/*")
    }

    /// The client named by the last chunk of a `sweeps/submit/*` or `sweeps/cancel/*` key.
    pub fn client_of<'a>(&self, key: &'a str) -> Option<&'a str> {
        let rest = key.strip_prefix(&self.prefix)?.strip_prefix('/')?;
        rest.strip_prefix("sweeps/submit/")
            .or_else(|| rest.strip_prefix("sweeps/cancel/"))
            .filter(|c| !c.is_empty() && !c.contains('/'))
    }

    pub fn workers_list(&self) -> String {
        self.key("workers/list")
    }

    /// Liveliness token of the coordinator.
    pub fn coordinator_token(&self) -> String {
        self.key("alive/coordinator")
    }

    /// Liveliness token of one worker.
    pub fn worker_token(&self, worker: &str) -> String {
        self.key(&format!("alive/workers/{worker}"))
    }

    /// All worker liveliness tokens.
    pub fn worker_tokens(&self) -> String {
        self.key("alive/workers/*")
    }

    /// The worker name in a worker token key.
    pub fn worker_of_token<'a>(&self, key: &'a str) -> Option<&'a str> {
        key.strip_prefix(&self.prefix)?
            .strip_prefix("/alive/workers/")
    }

    /// The coordinator's hint to idle workers that there is work again (an empty
    /// publication; workers also poll, so a lost hint costs only latency).
    pub fn jobs_available(&self) -> String {
        self.key("jobs/available")
    }

    /// Progress publications of one sweep.
    pub fn progress(&self, sweep: &str) -> String {
        self.key(&format!("progress/{sweep}"))
    }
}

/// A worker name usable in a key: letters, digits, `-`, `_`, `.` only.
pub fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    /// Every key of the key table in `schemas/PROTOCOL.md`: the first column, and the
    /// wildcard a queryable is declared on (in parentheses).
    fn documented() -> BTreeSet<String> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../schemas/PROTOCOL.md");
        let text = std::fs::read_to_string(path).unwrap();
        let mut keys = BTreeSet::new();
        for row in text.lines().filter(|l| l.starts_with("| `P/")) {
            let cells: Vec<&str> = row.split('|').collect();
            for cell in &cells[1..3] {
                for (i, part) in cell.split('`').enumerate() {
                    if i % 2 == 1 && part.starts_with("P/") {
                        keys.insert(part.to_string());
                    }
                }
            }
        }
        keys
    }

    #[test]
    fn the_key_table_of_the_protocol_is_the_key_space_of_the_code() {
        let keys = Keys::new("P");
        let (w, s) = ("<worker>", "<sweep>");
        let code: BTreeSet<String> = [
            keys.jobs_next(w),
            keys.jobs_next_any(),
            keys.jobs_renew(w),
            keys.jobs_renew_any(),
            keys.sweeps_text(),
            keys.results_submit(w),
            keys.results_submit_any(),
            keys.sweeps_submit("<client>"),
            keys.sweeps_submit_any(),
            keys.sweeps_status(),
            keys.sweeps_cancel("<client>"),
            keys.sweeps_cancel_any(),
            keys.maps(),
            keys.workers_list(),
            keys.jobs_available(),
            keys.progress(s),
            keys.coordinator_token(),
            keys.worker_token("<name>"),
        ]
        .into_iter()
        .collect();
        assert_eq!(documented(), code);
        assert_eq!(keys.worker_of("P/jobs/next/lab-7"), Some("lab-7"));
        assert_eq!(keys.client_of("P/sweeps/cancel/alice"), Some("alice"));
        assert_eq!(keys.worker_of_token("P/alive/workers/lab-7"), Some("lab-7"));
    }
}
