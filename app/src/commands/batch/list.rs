//! Which datasets a batch runs: paths given, or a list file (`PATH` or `NAME<TAB>PATH` a line), named
//! for their output folders, and split into interleaved shards for array jobs.
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// One dataset of a batch: its output folder's name and its input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The output folder's name, unique in the batch.
    pub name: String,
    /// The dataset's path (a folder or an ILC walk file).
    pub input: PathBuf,
}

/// The datasets of `inputs`, named by [`names`].
pub fn entries(inputs: &[PathBuf]) -> Vec<Entry> {
    names(inputs)
        .into_iter()
        .zip(inputs)
        .map(|(name, input)| Entry {
            name,
            input: input.clone(),
        })
        .collect()
}

/// Reads a list file: one dataset a line, `PATH` or `NAME<TAB>PATH`; blank lines and `#` comments are
/// skipped; a relative path is relative to the list file's folder. Names not given are made by [`names`].
pub fn read_list(path: &Path) -> Result<Vec<Entry>> {
    let text = crate::error::read_text(path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut given: Vec<(Option<String>, PathBuf)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        let (name, p) = match line.split_once('\t') {
            Some((n, p)) => {
                let n = n.trim();
                let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
                if n.is_empty() || n.starts_with('.') || !n.chars().all(plain) {
                    return Err(Error::parse(
                        path,
                        i + 1,
                        format!("name {n:?}: letters, digits, '_', '-' and '.' only, not first"),
                    ));
                }
                (Some(n.to_string()), p.trim())
            }
            None => (None, line.trim()),
        };
        if p.is_empty() {
            return Err(Error::parse(path, i + 1, "no dataset path"));
        }
        let p = Path::new(p);
        given.push((
            name,
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.join(p)
            },
        ));
    }
    if given.is_empty() {
        return Err(Error::parse(path, 0, "the list names no dataset"));
    }
    let paths: Vec<PathBuf> = given.iter().map(|g| g.1.clone()).collect();
    let made = names(&paths);
    let out: Vec<Entry> = given
        .into_iter()
        .zip(made)
        .map(|((name, input), made)| Entry {
            name: name.unwrap_or(made),
            input,
        })
        .collect();
    let mut seen = std::collections::BTreeSet::new();
    for e in &out {
        if !seen.insert(e.name.clone()) {
            return Err(Error::parse(
                path,
                0,
                format!("two datasets are named {:?}", e.name),
            ));
        }
    }
    Ok(out)
}

/// Output folder names: each input's last path component, with its parent's in front when two inputs
/// share it (`site1_F4`), and a number after when even that repeats.
pub fn names(inputs: &[PathBuf]) -> Vec<String> {
    let part = |p: &Path, n: usize| -> String {
        let comps: Vec<String> = p
            .components()
            .filter_map(|c| match c {
                std::path::Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
                _ => None,
            })
            .collect();
        let start = comps.len().saturating_sub(n);
        let safe = crate::run_folder::safe(&comps[start..].join("_"));
        if safe.is_empty() || safe.starts_with('.') {
            format!("dataset{safe}")
        } else {
            safe
        }
    };
    let short: Vec<String> = inputs.iter().map(|p| part(p, 1)).collect();
    let mut names: Vec<String> = inputs
        .iter()
        .zip(&short)
        .map(|(p, s)| {
            if short.iter().filter(|t| *t == s).count() > 1 {
                part(p, 2)
            } else {
                s.clone()
            }
        })
        .collect();
    let mut seen = std::collections::BTreeMap::<String, usize>::new();
    for n in &mut names {
        let k = seen.entry(n.clone()).or_insert(0);
        *k += 1;
        if *k > 1 {
            n.push_str(&format!("-{k}"));
        }
    }
    names
}

/// A part of a batch: the `index`-th (from 0) of `count` interleaved parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which part, from 0.
    pub index: usize,
    /// How many parts the batch is split into (at least 1).
    pub count: usize,
}

impl Shard {
    /// The whole batch.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// `K/N`, or `auto`: from Slurm's `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`) and
    /// `SLURM_ARRAY_TASK_COUNT`, or from a Kubernetes Indexed Job's `JOB_COMPLETION_INDEX` with
    /// `count` (`--shard-count`). `env` looks a variable up.
    pub fn parse(
        spec: &str,
        count: Option<usize>,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<Shard> {
        let num = |name: &str, v: &str| -> Result<usize> {
            v.trim()
                .parse()
                .map_err(|_| Error::Options(format!("{name}={v:?} is not a whole number")))
        };
        let shard = if spec == "auto" {
            if let Some(id) = env("SLURM_ARRAY_TASK_ID") {
                let id = num("SLURM_ARRAY_TASK_ID", &id)?;
                let min = env("SLURM_ARRAY_TASK_MIN")
                    .map(|m| num("SLURM_ARRAY_TASK_MIN", &m))
                    .transpose()?
                    .unwrap_or(0);
                let n = match (env("SLURM_ARRAY_TASK_COUNT"), count) {
                    (Some(c), _) => num("SLURM_ARRAY_TASK_COUNT", &c)?,
                    (None, Some(c)) => c,
                    (None, None) => {
                        return Err(Error::Options(
                            "--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not (give --shard-count)".into(),
                        ))
                    }
                };
                Shard {
                    index: id.checked_sub(min).ok_or_else(|| {
                        Error::Options(format!(
                            "--shard auto: SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
                        ))
                    })?,
                    count: n,
                }
            } else if let Some(i) = env("JOB_COMPLETION_INDEX") {
                let n = count.ok_or_else(|| {
                    Error::Options(
                        "--shard auto under a Kubernetes Indexed Job needs --shard-count N (its completions)".into(),
                    )
                })?;
                Shard {
                    index: num("JOB_COMPLETION_INDEX", &i)?,
                    count: n,
                }
            } else {
                return Err(Error::Options(
                    "--shard auto: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set (not an array task?)".into(),
                ));
            }
        } else {
            let (k, n) = spec
                .split_once('/')
                .ok_or_else(|| Error::Options(format!("--shard {spec:?}: give K/N or auto")))?;
            Shard {
                index: num("K", k)?,
                count: num("N", n)?,
            }
        };
        if shard.count == 0 || shard.index >= shard.count {
            return Err(Error::Options(format!(
                "shard {} of {}: need 0 <= K < N",
                shard.index, shard.count
            )));
        }
        Ok(shard)
    }

    /// Its datasets: every `count`-th of `entries` from the `index`-th, in list order.
    pub fn select(&self, entries: &[Entry]) -> Vec<Entry> {
        entries
            .iter()
            .enumerate()
            .filter(|(i, _)| i % self.count == self.index)
            .map(|(_, e)| e.clone())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_readable() {
        let n = names(&[
            PathBuf::from("data/site1/F4"),
            PathBuf::from("data/site2/F4"),
            PathBuf::from("data/site1/B1"),
            PathBuf::from("x/F4"),
            PathBuf::from("/"),
        ]);
        assert_eq!(n, ["site1_F4", "site2_F4", "B1", "x_F4", "dataset"]);
    }

    #[test]
    fn lists_name_paths_and_shards_interleave() {
        let dir = std::env::temp_dir().join(format!("rfslam-list-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let list = dir.join("list.txt");
        std::fs::write(&list, "# datasets\nsite1/F4\n\nmall\t/abs/B1\nsite2/F4\n").unwrap();
        let e = read_list(&list).unwrap();
        let got: Vec<(&str, PathBuf)> = e
            .iter()
            .map(|e| (e.name.as_str(), e.input.clone()))
            .collect();
        assert_eq!(
            got,
            [
                ("site1_F4", dir.join("site1/F4")),
                ("mall", PathBuf::from("/abs/B1")),
                ("site2_F4", dir.join("site2/F4")),
            ]
        );
        std::fs::write(&list, "a\tx\n.b\ty\n").unwrap();
        let err = read_list(&list).unwrap_err().to_string();
        assert!(err.contains("list.txt:2"), "{err}");
        std::fs::write(&list, "a\tx\na\ty\n").unwrap();
        assert!(read_list(&list)
            .unwrap_err()
            .to_string()
            .contains("two datasets"));
        std::fs::remove_dir_all(&dir).unwrap();
        // Shards: interleaved, together the whole list once.
        let all: Vec<Entry> = (0..7)
            .map(|i| Entry {
                name: format!("d{i}"),
                input: PathBuf::from(format!("d{i}")),
            })
            .collect();
        let parts: Vec<Vec<String>> = (0..3)
            .map(|k| {
                Shard { index: k, count: 3 }
                    .select(&all)
                    .into_iter()
                    .map(|e| e.name)
                    .collect()
            })
            .collect();
        assert_eq!(
            parts,
            [vec!["d0", "d3", "d6"], vec!["d1", "d4"], vec!["d2", "d5"]]
        );
    }

    #[test]
    fn shards_come_from_arguments_or_the_array_job() {
        let none = |_: &str| None;
        assert_eq!(
            Shard::parse("1/4", None, none).unwrap(),
            Shard { index: 1, count: 4 }
        );
        assert!(Shard::parse("4/4", None, none).is_err());
        assert!(Shard::parse("auto", None, none)
            .unwrap_err()
            .to_string()
            .contains("not an array task"));
        let slurm = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("12".to_string()),
            "SLURM_ARRAY_TASK_MIN" => Some("10".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("3".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::parse("auto", None, slurm).unwrap(),
            Shard { index: 2, count: 3 }
        );
        let k8s = |k: &str| (k == "JOB_COMPLETION_INDEX").then(|| "1".to_string());
        assert!(Shard::parse("auto", None, k8s).is_err());
        assert_eq!(
            Shard::parse("auto", Some(2), k8s).unwrap(),
            Shard { index: 1, count: 2 }
        );
    }
}
