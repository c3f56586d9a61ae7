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

/// The 1-based line of the first key path that `message` names (`refit.rotation_sigma must be ...`)
/// and `text` sets; 0 when it sets none of them (a default the message is about).
pub fn key_line(text: &str, message: &str) -> usize {
    let Ok(doc) = toml_edit::ImDocument::parse(text) else {
        return 0;
    };
    let is_key = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '.';
    let line = |at: usize| text[..at.min(text.len())].matches('\n').count() + 1;
    // The line of the deepest part of `path` the file sets, and whether it sets all of it.
    let find = |path: &str| {
        let mut table: &dyn toml_edit::TableLike = doc.as_table();
        let (mut found, mut parts) = (None, path.trim_matches('.').split('.').peekable());
        while let Some(part) = parts.next() {
            let Some((key, item)) = table.get_key_value(part) else {
                return (found, false);
            };
            found = key.span().or_else(|| item.span()).map(|s| line(s.start));
            match item.as_table_like() {
                Some(t) => table = t,
                None => return (found, parts.peek().is_none()),
            }
        }
        (found, true)
    };
    let words: Vec<&str> = (message.split(|c: char| !is_key(c)))
        .filter(|w| !w.is_empty())
        .collect();
    // A key the file sets whole first ("frames.matches and frames.min_support ..." names the second),
    // then the deepest table it sets. After a table's name, a key is in that table:
    // "motion.tango_noise: sigma_xy0 must ...".
    let paths: Vec<String> = (words.iter().enumerate())
        .flat_map(|(i, w)| {
            let joined = words.get(i + 1).map(|next| format!("{w}.{next}"));
            joined.into_iter().chain([w.to_string()])
        })
        .collect();
    let whole = paths.iter().find_map(|p| match find(p) {
        (Some(l), true) => Some(l),
        _ => None,
    });
    whole
        .or_else(|| paths.iter().find_map(|p| find(p).0))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::key_line;

    #[test]
    fn an_error_names_the_line_of_its_key() {
        let text = "# a config\n[refit]\nscale_sigma = 0.1\nrotation_sigma = 9.0\n\n[motion.tango_noise]\nsigma_xy0 = -1\n";
        assert_eq!(
            key_line(
                text,
                "refit.rotation_sigma must be at most 0.785 rad, got 9"
            ),
            4
        );
        assert_eq!(
            key_line(text, "motion.tango_noise: sigma_xy0 must be positive"),
            7
        );
        // Inline tables and dotted keys too.
        let inline = "motion = { axis_gate = 2.0 }\nrefit.scale_sigma = 3\n";
        assert_eq!(key_line(inline, "motion.axis_gate must be below pi/4"), 1);
        assert_eq!(
            key_line(inline, "refit.scale_sigma must be at most 0.25"),
            2
        );
        let two = "[frames]\nmin_support = 0\n";
        assert_eq!(
            key_line(
                two,
                "frames.matches and frames.min_support must be at least 1"
            ),
            2
        );
        assert_eq!(key_line(two, "frames.matches must be at least 1"), 1);
        // A message about a key the file does not set names no line.
        assert_eq!(key_line(text, "loops.variance_scale must be positive"), 0);
    }
}
