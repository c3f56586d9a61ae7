//! Reading TOML files (configs, `user.toml`): an error names the file and the line.
use crate::error::{Error, Result};
use std::path::Path;

/// Deserialises a TOML file's text, an error naming the file and the line.
pub fn from_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
            .unwrap_or(0);
        Error::parse(path, line, e.message().to_string())
    })
}
