//! The crate's error type: every failure names what the user gave (file, line) and what is wrong.
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
/// The error of every fallible call: what the user gave and what is wrong with it.
pub enum Error {
    /// Malformed input at a line of a file (line 0: the file as a whole).
    #[error("{}{}: {reason}", file.display(), line_suffix(*line))]
    Parse {
        /// The file.
        file: PathBuf,
        /// The 1-based line (0: the file as a whole).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        #[source]
        /// The system's error.
        source: std::io::Error,
    },
    /// Options or parameters that make no sense (solver, pipeline, simulation or command-line).
    #[error("invalid options: {0}")]
    Options(String),
    /// The backend failed (linear solver breakdown, Ceres failure, C++ exception).
    #[error("{backend} backend failed: {message}")]
    Solve {
        /// The backend's name.
        backend: &'static str,
        /// What it said.
        message: String,
    },
    /// Anything else the user must fix (an empty graph, an unknown backend, ...).
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    /// A parse error at `line` of `file`.
    pub fn parse(file: impl Into<PathBuf>, line: usize, reason: impl Into<String>) -> Self {
        Error::Parse {
            file: file.into(),
            line,
            reason: reason.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// The text of the file at `path`; bytes that are not UTF-8 are an error naming their line (the
/// standard reader says only "stream did not contain valid UTF-8").
pub fn read_text(path: &std::path::Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
        Error::parse(
            path,
            line,
            format!("byte 0x{:02x} is not UTF-8 text", bytes[at]),
        )
    })
}

/// `:LINE`, or nothing for line 0 (an error about the whole file, such as a config value out of range).
fn line_suffix(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    #[test]
    fn text_that_is_not_utf8_names_its_line() {
        let path = std::env::temp_dir().join(format!("rfslam-latin1-{}.toml", std::process::id()));
        std::fs::write(&path, b"[run]\nname = \"caf\xe9\"\n").unwrap();
        let e = super::read_text(&path).unwrap_err().to_string();
        assert!(e.ends_with(":2: byte 0xe9 is not UTF-8 text"), "{e}");
        std::fs::write(&path, "[run]\nname = \"café\"\n").unwrap();
        assert!(super::read_text(&path).unwrap().contains("café"));
        std::fs::remove_file(&path).unwrap();
    }
}
