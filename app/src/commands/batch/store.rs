//! A batch's output folder, shared by every process that writes into it (shards of an array job, a
//! rerun): each dataset is claimed by a lock (`OUT/.NAME.lock`, released by the system when its holder
//! dies, even by SIGKILL), written in `OUT/.NAME.partial` and renamed to `OUT/NAME` when done, so a
//! killed batch loses only the datasets in flight and no two processes write one file. A dataset that
//! failed leaves `OUT/NAME.failed.json`.
use crate::error::{Error, Result};
use std::fs::{File, TryLockError};
use std::path::{Path, PathBuf};

/// The output folder.
pub struct Store {
    out: PathBuf,
}

/// A dataset this process holds the lock of.
pub struct Claim {
    _lock: File,
    out: PathBuf,
    name: String,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| Error::io(path, e)
}

impl Store {
    /// Opens (creating) the output folder.
    pub fn open(out: &Path) -> Result<Store> {
        if out.exists() && !out.is_dir() {
            return Err(Error::Invalid(format!(
                "{} exists and is not a folder",
                out.display()
            )));
        }
        std::fs::create_dir_all(out).map_err(io(out))?;
        Ok(Store {
            out: out.to_path_buf(),
        })
    }

    /// `OUT/NAME`, the finished dataset's folder.
    pub fn done_dir(&self, name: &str) -> PathBuf {
        self.out.join(name)
    }

    /// `OUT/NAME.failed.json`.
    pub fn failed_file(&self, name: &str) -> PathBuf {
        self.out.join(format!("{name}.failed.json"))
    }

    fn lock_file(&self, name: &str) -> PathBuf {
        self.out.join(format!(".{name}.lock"))
    }

    /// Takes dataset `name`'s lock, or `None` when another process holds it.
    pub fn claim(&self, name: &str) -> Result<Option<Claim>> {
        let path = self.lock_file(name);
        let file = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io(&path))?;
        match file.try_lock() {
            Ok(()) => Ok(Some(Claim {
                _lock: file,
                out: self.out.clone(),
                name: name.to_string(),
            })),
            Err(TryLockError::WouldBlock) => Ok(None),
            Err(TryLockError::Error(e)) => Err(Error::io(&path, e)),
        }
    }

    /// Removes what killed runs left (`.NAME.partial`, `.NAME.old`, `.NAME.partial.stopped`) wherever nobody holds the lock;
    /// returns the datasets it cleaned up after.
    pub fn clean_up(&self) -> Result<Vec<String>> {
        let mut cleaned = Vec::new();
        let mut names: Vec<String> = Vec::new();
        for e in std::fs::read_dir(&self.out).map_err(io(&self.out))? {
            let n = e
                .map_err(io(&self.out))?
                .file_name()
                .to_string_lossy()
                .into_owned();
            for suffix in [".partial", ".old", ".partial.stopped"] {
                if let Some(name) = n.strip_prefix('.').and_then(|m| m.strip_suffix(suffix)) {
                    names.push(name.to_string());
                }
            }
        }
        names.sort();
        names.dedup();
        for name in names {
            if let Some(claim) = self.claim(&name)? {
                claim.clear()?;
                cleaned.push(name);
            }
        }
        Ok(cleaned)
    }
}

impl Claim {
    fn partial(&self) -> PathBuf {
        self.out.join(format!(".{}.partial", self.name))
    }

    fn old(&self) -> PathBuf {
        self.out.join(format!(".{}.old", self.name))
    }

    /// Removes this dataset's unfinished work.
    fn clear(&self) -> Result<()> {
        let stopped = self.out.join(format!(".{}.partial.stopped", self.name));
        for p in [self.partial(), self.old(), stopped] {
            if p.exists() {
                std::fs::remove_dir_all(&p).map_err(io(&p))?;
            }
        }
        Ok(())
    }

    /// A fresh, empty folder to write the dataset's results in.
    pub fn start(&self) -> Result<PathBuf> {
        self.clear()?;
        let p = self.partial();
        std::fs::create_dir(&p).map_err(io(&p))?;
        Ok(p)
    }

    /// Puts the written results in place of any earlier ones, and removes an earlier failure's record.
    pub fn commit(self) -> Result<()> {
        let (done, old) = (self.out.join(&self.name), self.old());
        if done.exists() {
            std::fs::rename(&done, &old).map_err(io(&done))?;
        }
        std::fs::rename(self.partial(), &done).map_err(io(&done))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(io(&old))?;
        }
        let failed = self.out.join(format!("{}.failed.json", self.name));
        if failed.exists() {
            std::fs::remove_file(&failed).map_err(io(&failed))?;
        }
        Ok(())
    }

    /// Records a failure (`json`, written whole), leaving any earlier results as they were.
    pub fn fail(self, json: &str) -> Result<()> {
        let p = self.partial();
        if p.exists() {
            std::fs::remove_dir_all(&p).map_err(io(&p))?;
        }
        let path = self.out.join(format!("{}.failed.json", self.name));
        crate::io::output::write_file_atomically(&path, json.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claim_is_exclusive_and_commits_whole() {
        let dir = std::env::temp_dir().join(format!("rfslam-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let store = Store::open(&dir).unwrap();
        let claim = store.claim("a").unwrap().unwrap();
        // Another holder (a second open file description, as another process has) is refused.
        assert!(store.claim("a").unwrap().is_none());
        let w = claim.start().unwrap();
        std::fs::write(w.join("x"), "1").unwrap();
        // Nothing is cleaned while the lock is held.
        assert!(store.clean_up().unwrap().is_empty());
        claim.commit().unwrap();
        assert!(dir.join("a/x").is_file() && !dir.join(".a.partial").exists());
        // A killed run's partial folder is removed by the next one.
        std::fs::create_dir(dir.join(".b.partial")).unwrap();
        assert_eq!(store.clean_up().unwrap(), ["b"]);
        assert!(!dir.join(".b.partial").exists());
        // A failure leaves the earlier results and says why; a later success removes the record.
        let c = store.claim("a").unwrap().unwrap();
        c.start().unwrap();
        c.fail("{\"error\": \"boom\"}").unwrap();
        assert!(dir.join("a/x").is_file() && dir.join("a.failed.json").is_file());
        let c = store.claim("a").unwrap().unwrap();
        std::fs::write(c.start().unwrap().join("y"), "2").unwrap();
        c.commit().unwrap();
        assert!(dir.join("a/y").is_file() && !dir.join("a/x").exists());
        assert!(!dir.join("a.failed.json").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
