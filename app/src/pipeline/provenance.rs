//! Where a run's results come from: rfslam's version and commit, the configuration's hash, a
//! fingerprint of the input files, the backend, the host and the start and end times. `rfslam batch
//! --resume` skips a dataset whose report records the same input, options and version.
use crate::config::Config;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// A run's provenance, as `report.json` and the batch summary record it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// rfslam's version.
    pub version: String,
    /// The git commit rfslam was built from (`git describe`; empty outside a checkout).
    pub git_commit: String,
    /// SHA-256 of the configuration as run (every protocol-decided key filled), as TOML.
    pub config_hash: String,
    /// SHA-256 of the configuration as given: with the input and the version it decides the resolved
    /// one, so it is what a resume compares.
    pub options_hash: String,
    /// SHA-256 over the input files' relative paths, sizes and contents, in path order.
    pub input_fingerprint: String,
    /// The solver backend run with (`solver.backend`).
    pub backend: String,
    /// The host's name (`unknown` when it cannot be read).
    pub host: String,
    /// When the run started, UTC, RFC 3339.
    pub started_at: String,
    /// When the run finished, UTC, RFC 3339.
    pub finished_at: String,
}

impl Provenance {
    /// The provenance of a run of `given` (resolved to `resolved`) on the input at `input`, between
    /// `started` and now. `fingerprint` is the input's, when the caller has hashed it already.
    pub fn of_run(
        given: &Config,
        resolved: &Config,
        input: &Path,
        fingerprint: Option<&str>,
        started: SystemTime,
    ) -> Result<Self> {
        Ok(Provenance {
            version: version().into(),
            git_commit: git_commit().into(),
            config_hash: config_hash(resolved),
            options_hash: config_hash(given),
            input_fingerprint: match fingerprint {
                Some(f) => f.to_string(),
                None => input_fingerprint(input)?,
            },
            backend: resolved.solver.backend.clone(),
            host: host(),
            started_at: rfc3339(started),
            finished_at: rfc3339(SystemTime::now()),
        })
    }

    /// Whether a run recorded as `self` is one of the same input, options and version as `other`.
    pub fn same_work(&self, other: &Provenance) -> bool {
        self.version == other.version
            && self.options_hash == other.options_hash
            && self.input_fingerprint == other.input_fingerprint
    }

    /// What differs from `other` in the work, in words (empty when it is the same work).
    pub fn differences(&self, other: &Provenance) -> Vec<&'static str> {
        let mut d = Vec::new();
        if self.version != other.version {
            d.push("rfslam version");
        }
        if self.options_hash != other.options_hash {
            d.push("configuration");
        }
        if self.input_fingerprint != other.input_fingerprint {
            d.push("input files");
        }
        d
    }
}

/// rfslam's version.
pub fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

/// The git commit rfslam was built from, or empty.
pub fn git_commit() -> &'static str {
    env!("RFSLAM_GIT_COMMIT")
}

fn hex(digest: impl AsRef<[u8]>) -> String {
    digest.as_ref().iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of `config` as TOML.
pub fn config_hash(config: &Config) -> String {
    let text = toml::to_string(config).expect("a config serialises");
    hex(Sha256::digest(text.as_bytes()))
}

/// SHA-256 over every file under `input` (or `input` itself): relative path, size and contents, in
/// path order. Hidden files are skipped; an input that is not on disk (a dataset made in memory) has
/// none.
pub fn input_fingerprint(input: &Path) -> Result<String> {
    let mut files = Vec::new();
    if !input.exists() {
        return Ok(String::new());
    }
    if input.is_dir() {
        // Each folder with the real paths of the folders above it: a link back up the tree is a loop,
        // skipped; a link to a folder elsewhere (an alias) is hashed under its own name.
        let mut stack = vec![(input.to_path_buf(), Vec::<PathBuf>::new())];
        while let Some((dir, mut above)) = stack.pop() {
            let real = std::fs::canonicalize(&dir).map_err(|e| Error::io(&dir, e))?;
            if above.contains(&real) {
                continue;
            }
            above.push(real);
            for e in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
                let p = e.map_err(|e| Error::io(&dir, e))?.path();
                if p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
                {
                    continue;
                }
                if p.is_dir() {
                    stack.push((p, above.clone()));
                } else {
                    files.push(p);
                }
            }
        }
    } else {
        files.push(input.to_path_buf());
    }
    files.sort();
    let mut h = Sha256::new();
    for f in &files {
        let rel = f
            .strip_prefix(input)
            .unwrap_or(f)
            .to_string_lossy()
            .into_owned();
        // A link that leads nowhere (dangling, or to itself) is no input the run read: its target's
        // name stands for it.
        let bytes = match (std::fs::read(f), std::fs::read_link(f)) {
            (Ok(b), _) => b,
            (Err(_), Ok(target)) => target.to_string_lossy().into_owned().into_bytes(),
            (Err(e), Err(_)) => return Err(Error::io(f, e)),
        };
        h.update((rel.len() as u64).to_le_bytes());
        h.update(rel.as_bytes());
        h.update((bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
    Ok(hex(h.finalize()))
}

/// This process's peak resident memory so far, bytes (Linux's `VmHWM`; `None` elsewhere).
pub fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// This machine's name.
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// `t` as UTC RFC 3339 with milliseconds, e.g. `2026-12-21T16:43:30.120Z`.
pub fn rfc3339(t: SystemTime) -> String {
    let d = t.duration_since(SystemTime::UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = if month <= 2 { y + 1 } else { y };
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        d.subsec_millis()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn times_are_utc_rfc3339() {
        assert_eq!(rfc3339(SystemTime::UNIX_EPOCH), "1970-01-01T00:00:00.000Z");
        let t = SystemTime::UNIX_EPOCH + Duration::from_millis(1_798_216_210_120);
        assert_eq!(rfc3339(t), "2026-12-25T16:30:10.120Z");
        let leap = SystemTime::UNIX_EPOCH + Duration::from_secs(951_782_400);
        assert_eq!(rfc3339(leap), "2000-02-29T00:00:00.000Z");
    }

    #[test]
    fn the_input_fingerprint_follows_names_and_contents() {
        let dir = std::env::temp_dir().join(format!("rfslam-prov-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("a")).unwrap();
        std::fs::write(dir.join("a/x.txt"), "1").unwrap();
        let one = input_fingerprint(&dir).unwrap();
        assert_eq!(one, input_fingerprint(&dir).unwrap());
        std::fs::write(dir.join(".hidden"), "ignored").unwrap();
        assert_eq!(one, input_fingerprint(&dir).unwrap());
        std::fs::write(dir.join("a/x.txt"), "2").unwrap();
        let two = input_fingerprint(&dir).unwrap();
        assert_ne!(one, two);
        std::fs::rename(dir.join("a/x.txt"), dir.join("a/y.txt")).unwrap();
        let three = input_fingerprint(&dir).unwrap();
        assert_ne!(two, three);
        // A link back up the tree is a loop: its folder was read already, and the hash holds.
        std::os::unix::fs::symlink("..", dir.join("a/up")).unwrap();
        assert_eq!(three, input_fingerprint(&dir).unwrap());
        // A link to a folder beside it is an alias: hashed under its own name too.
        std::os::unix::fs::symlink("a", dir.join("b")).unwrap();
        // A link to itself, and one to nothing, are hashed by their targets' names.
        std::os::unix::fs::symlink("self", dir.join("a/self")).unwrap();
        std::os::unix::fs::symlink("gone", dir.join("a/dangling")).unwrap();
        assert_ne!(three, input_fingerprint(&dir).unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
