//! The crate's error type: every failure names what the user gave (file, line) and what is wrong.
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Malformed input at a line of a file (line 0: the file as a whole).
    #[error("{}{}: {reason}", file.display(), line_suffix(*line))]
    Parse {
        file: PathBuf,
        line: usize,
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Options or parameters that make no sense (solver, pipeline, simulation or command-line).
    #[error("invalid options: {0}")]
    Options(String),
    /// The backend failed (linear solver breakdown, Ceres failure, C++ exception).
    #[error("{backend} backend failed: {message}")]
    Solve {
        backend: &'static str,
        message: String,
    },
    /// Anything else the user must fix (an empty graph, an unknown backend, ...).
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    pub fn parse(file: impl Into<PathBuf>, line: usize, reason: impl Into<String>) -> Self {
        Error::Parse {
            file: file.into(),
            line,
            reason: reason.into(),
        }
    }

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

pub type Result<T, E = Error> = std::result::Result<T, E>;
