//! The coordinator's secret: 32 random bytes in `<results>/coordinator.secret` (mode
//! 0600, made on first open), and the epoch (how many times the folder was opened, in
//! `<results>/coordinator.epoch`). Under it the coordinator
//!
//! - signs every lease it grants (HMAC-SHA3-256 of sweep, sweep hash, range, worker and
//!   epoch), so that after a restart it takes exactly the hand-ins of leases it granted,
//!   and nothing else;
//! - chooses the jobs it verifies, by a keyed hash of the sweep and the job's block, so a
//!   worker cannot tell whether the job it runs will be run again elsewhere.

use crate::error::StoreError;
use hmac::{Hmac, Mac};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use sha3::Sha3_256;
use std::io::Read;
use std::path::Path;
use tactbench_schemas::messages::Lease;
use tactbench_tables::layout::{write_atomic, FileError};

type Keyed = Hmac<Sha3_256>;

const SECRET_FILE: &str = "coordinator.secret";
const EPOCH_FILE: &str = "coordinator.epoch";

/// The secret key and this coordinator's epoch.
pub struct Secret {
    key: [u8; 32],
    epoch: u64,
}

impl Secret {
    /// Reads the results folder's secret (making it when missing) and starts the next
    /// epoch.
    pub fn open(results: &Path) -> Result<Secret, StoreError> {
        let key = read_or_make_key(results)?;
        let epoch_path = results.join(EPOCH_FILE);
        let previous = match std::fs::read_to_string(&epoch_path) {
            Ok(text) => text
                .trim()
                .parse::<u64>()
                .map_err(|e| StoreError::damaged(&epoch_path, format!("not an epoch: {e}")))?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => 0,
            Err(e) => return Err(FileError::at(&epoch_path)(e).into()),
        };
        let epoch = previous + 1;
        write_atomic(&epoch_path, format!("{epoch}\n").as_bytes())?;
        Ok(Secret { key, epoch })
    }

    /// The folder's secret and current epoch, read only (nothing is made or bumped): for
    /// tools and tests that must know what the coordinator chose.
    pub fn read(results: &Path) -> Result<Secret, StoreError> {
        let path = results.join(SECRET_FILE);
        let bytes = std::fs::read(&path).map_err(FileError::at(&path))?;
        let key = bytes.try_into().map_err(|b: Vec<u8>| {
            StoreError::damaged(&path, format!("{} bytes, not 32", b.len()))
        })?;
        let epoch_path = results.join(EPOCH_FILE);
        let epoch = std::fs::read_to_string(&epoch_path)
            .ok()
            .and_then(|t| t.trim().parse().ok())
            .unwrap_or(0);
        Ok(Secret { key, epoch })
    }

    /// This coordinator's epoch.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    fn keyed(&self, tag: &str) -> Keyed {
        let mut mac = Keyed::new_from_slice(&self.key).expect("HMAC takes any key length");
        field(&mut mac, tag.as_bytes());
        mac
    }

    fn lease_mac(&self, lease: &Lease, worker: &str) -> Keyed {
        let mut mac = self.keyed("lease");
        field(&mut mac, lease.sweep.as_bytes());
        field(&mut mac, lease.sweep_hash.as_bytes());
        field(&mut mac, worker.as_bytes());
        for number in [lease.start, lease.end, lease.epoch] {
            mac.update(&number.to_le_bytes());
        }
        mac
    }

    /// Stamps `lease` (granted to `worker` now) with this epoch and its MAC.
    pub fn sign(&self, lease: &mut Lease, worker: &str) {
        lease.epoch = self.epoch;
        lease.mac = hex(&self.lease_mac(lease, worker).finalize().into_bytes());
    }

    /// Whether `lease` was granted to `worker` by a coordinator with this secret (in this
    /// epoch or an earlier one).
    pub fn granted(&self, lease: &Lease, worker: &str) -> bool {
        let Some(tag) = unhex(&lease.mac) else {
            return false;
        };
        lease.epoch <= self.epoch && self.lease_mac(lease, worker).verify_slice(&tag).is_ok()
    }

    /// Whether job `job` of the sweep named `sweep` (text hash `hash`) is verified at
    /// `share`: a keyed hash of the three below `share` · 2^64.
    pub fn verifies(&self, sweep: &str, hash: &str, job: u64, share: f64) -> bool {
        self.picks("verify", sweep, hash, job, share)
    }

    /// The audit draws of one sweep (named `sweep`, text hash `hash`): see [`AuditDraws`].
    pub fn audit_draws(&self, sweep: &str, hash: &str) -> AuditDraws {
        let mut mac = self.keyed("audit");
        field(&mut mac, sweep.as_bytes());
        field(&mut mac, hash.as_bytes());
        let key: [u8; 32] = mac.finalize().into_bytes().into();
        AuditDraws {
            stream: ChaCha8Rng::from_seed(key),
        }
    }

    /// A keyed draw for (`purpose`, sweep, hash, number) below `share` · 2^64.
    fn picks(&self, purpose: &str, sweep: &str, hash: &str, number: u64, share: f64) -> bool {
        if share <= 0.0 {
            return false;
        }
        let mut mac = self.keyed(purpose);
        field(&mut mac, sweep.as_bytes());
        field(&mut mac, hash.as_bytes());
        mac.update(&number.to_le_bytes());
        let digest = mac.finalize().into_bytes();
        let draw = u64::from_le_bytes(digest[..8].try_into().expect("32 bytes"));
        (draw as f64) < share * 18_446_744_073_709_551_616.0
    }
}

/// Which scenes of one sweep are audited: a ChaCha8 stream keyed by the secret's HMAC of
/// the sweep, read at word `2·job` (so a job's draw costs one ChaCha block, not an HMAC,
/// and is the same whenever it is asked for).
pub struct AuditDraws {
    stream: ChaCha8Rng,
}

impl AuditDraws {
    /// Whether job `job`'s scene is audited at `share`.
    pub fn audits(&mut self, job: u64, share: f64) -> bool {
        if share <= 0.0 {
            return false;
        }
        self.stream.set_word_pos(u128::from(job) * 2);
        (self.stream.next_u64() as f64) < share * 18_446_744_073_709_551_616.0
    }
}

/// Feeds a length-prefixed field, so that no two field lists hash alike.
fn field(mac: &mut Keyed, bytes: &[u8]) {
    mac.update(&(bytes.len() as u64).to_le_bytes());
    mac.update(bytes);
}

fn read_or_make_key(results: &Path) -> Result<[u8; 32], StoreError> {
    let path = results.join(SECRET_FILE);
    match std::fs::read(&path) {
        Ok(bytes) => bytes
            .try_into()
            .map_err(|b: Vec<u8>| StoreError::damaged(&path, format!("{} bytes, not 32", b.len()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let mut key = [0u8; 32];
            std::fs::File::open("/dev/urandom")
                .and_then(|mut f| f.read_exact(&mut key))
                .map_err(FileError::at(Path::new("/dev/urandom")))?;
            write_private(&path, &key)?;
            Ok(key)
        }
        Err(e) => Err(FileError::at(&path)(e).into()),
    }
}

/// Writes `bytes` atomically to a file only its owner may read.
fn write_private(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    use std::os::unix::fs::PermissionsExt;
    tactbench_tables::layout::write_atomic_with(path, |file: std::fs::File| {
        file.set_permissions(std::fs::Permissions::from_mode(0o600))
            .map_err(FileError::at(path))?;
        let mut file = file;
        std::io::Write::write_all(&mut file, bytes).map_err(FileError::at(path))?;
        Ok::<_, StoreError>(file)
    })
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Option<Vec<u8>> {
    if text.len() != 64 || !text.is_ascii() {
        return None;
    }
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lease_checks_only_for_its_worker_range_and_folder_and_survives_a_reopen() {
        let dir = std::env::temp_dir().join(format!("tactbench-secret-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let first = Secret::open(&dir).unwrap();
        let mut lease = Lease {
            sweep: "s".into(),
            sweep_hash: "h".into(),
            start: 3,
            end: 9,
            ..Lease::default()
        };
        first.sign(&mut lease, "w");
        assert!(first.granted(&lease, "w"));
        assert!(!first.granted(&lease, "x"), "another worker");
        let mut wider = lease.clone();
        wider.end = 10;
        assert!(!first.granted(&wider, "w"), "another range");
        let reopened = Secret::open(&dir).unwrap();
        assert_eq!(reopened.epoch(), first.epoch() + 1);
        assert!(reopened.granted(&lease, "w"), "after a restart");
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(dir.join(SECRET_FILE))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o600);
        let other = dir.join("other");
        assert!(
            !Secret::open(&other).unwrap().granted(&lease, "w"),
            "another secret"
        );
        let share = (0..20_000)
            .filter(|&b| first.verifies("s", "h", b, 0.05))
            .count();
        assert!((800..1200).contains(&share), "{share} of 20000 blocks");
        let mut draws = first.audit_draws("s", "h");
        let audited: Vec<u64> = (0..20_000).filter(|&j| draws.audits(j, 0.05)).collect();
        assert!(
            (800..1200).contains(&audited.len()),
            "{} of 20000 scenes",
            audited.len()
        );
        let again: Vec<u64> = (0..20_000)
            .rev()
            .filter(|&j| draws.audits(j, 0.05))
            .collect();
        assert_eq!(
            again.into_iter().rev().collect::<Vec<_>>(),
            audited,
            "in any order"
        );
        let mut other = reopened.audit_draws("t", "h");
        assert_ne!(
            (0..20_000)
                .filter(|&j| other.audits(j, 0.05))
                .collect::<Vec<_>>(),
            audited,
            "another sweep, other scenes"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
