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
