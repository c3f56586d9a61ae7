//! Writing results safely: an output folder is filled in a hidden sibling and renamed into place, so a
//! failed run never leaves half a result looking like a whole one, and nothing the user has is overwritten.
use crate::error::{Error, Result};
use std::path::Path;

/// Refuses a folder that already holds something.
pub fn check_output_dir(out: &Path) -> Result<()> {
    if let Ok(mut entries) = std::fs::read_dir(out) {
        if entries.next().is_some() {
            return Err(Error::Invalid(format!(
                "{} exists and is not empty: choose another output folder or remove it",
                out.display()
            )));
        }
    } else if out.exists() {
        return Err(Error::Invalid(format!(
            "{} exists and is not a folder",
            out.display()
        )));
    } else if out.symlink_metadata().is_ok() {
        return Err(Error::Invalid(format!(
            "{} is a symbolic link to nothing: choose another output folder or remove it",
            out.display()
        )));
    }
    // The nearest existing ancestor must be a folder, or the run would fail only when it writes.
    if let Some(up) = out
        .ancestors()
        .skip(1)
        .find(|a| a.as_os_str().is_empty() || a.exists())
    {
        if !up.as_os_str().is_empty() && !up.is_dir() {
            return Err(Error::Invalid(format!(
                "{}: {} is not a folder",
                out.display(),
                up.display()
            )));
        }
    }
    Ok(())
}

/// Runs `write` on a fresh folder beside `out`, then renames it to `out`.
pub fn write_dir_atomically(out: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    check_output_dir(out)?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if out.exists() {
        std::fs::remove_dir(out).map_err(|e| Error::io(out, e))?;
    }
    std::fs::rename(&tmp, out).map_err(|e| {
        let _ = std::fs::remove_dir_all(&tmp);
        Error::io(out, e)
    })
}

pub use rfslam_graph::io::write_file_atomically;

/// A CSV table in memory: `header`, then one record per row, quoted where a field needs it (a user
/// name with a comma stays one field).
pub fn csv_table(header: &[&str], rows: impl IntoIterator<Item = Vec<String>>) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    // Writing into memory cannot fail.
    let _ = w.write_record(header);
    for r in rows {
        // A short row would run into the next one: every caller writes the header's width.
        debug_assert_eq!(r.len(), header.len(), "a row as wide as the header");
        let _ = w.write_record(&r);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_writes_leave_nothing_and_full_folders_are_refused() {
        let base = std::env::temp_dir().join(format!("rfslam-output-{}", std::process::id()));
        let out = base.join("result");
        let _ = std::fs::remove_dir_all(&base);
        let r = write_dir_atomically(&out, |d| {
            std::fs::write(d.join("half.txt"), "x").unwrap();
            Err(Error::Invalid("boom".into()))
        });
        assert!(r.is_err());
        assert!(!out.exists());
        assert_eq!(
            std::fs::read_dir(&base).unwrap().count(),
            0,
            "no partial folder left behind"
        );
        write_dir_atomically(&out, |d| {
            std::fs::write(d.join("a.txt"), "x").map_err(|e| Error::io(d, e))
        })
        .unwrap();
        assert!(out.join("a.txt").is_file());
        assert!(write_dir_atomically(&out, |_| Ok(()))
            .unwrap_err()
            .to_string()
            .contains("not empty"));
        // Refused before any work: a link to nothing, and a folder under a file.
        let link = base.join("dangling");
        std::os::unix::fs::symlink(base.join("nowhere"), &link).unwrap();
        let e = check_output_dir(&link).unwrap_err().to_string();
        assert!(e.contains("symbolic link to nothing"), "{e}");
        std::fs::write(base.join("afile"), "x").unwrap();
        let e = check_output_dir(&base.join("afile/sub/deeper"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("afile is not a folder"), "{e}");
        assert!(check_output_dir(&base.join("new/sub")).is_ok());
        assert!(check_output_dir(Path::new("relative-new")).is_ok());
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn a_csv_table_quotes_a_name_with_a_comma() {
        let t = super::csv_table(&["user", "x"], [vec!["a,b".to_string(), "1".to_string()]]);
        assert_eq!(t, "user,x\n\"a,b\",1\n");
    }
}
