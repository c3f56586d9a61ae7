//! What a run says besides its results. A warning is something the user should act on. A note is an
//! optional stage that the start protocol turned on (not the config) telling why it found nothing to do.
//! Which it is depends on the config, so a stage records the config key it belongs to, and the run
//! sorts them at the end through the protocol table (`Config::protocol_decides`).
use crate::config::{Config, DecidedKey};

/// One thing said by a stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Said {
    /// The config key of the optional stage that found nothing to do, if that is what this is.
    pub stage_key: Option<DecidedKey>,
    /// The text said.
    pub text: String,
}

/// What the stages said, in the order they said it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics(Vec<Said>);

impl Diagnostics {
    /// A warning.
    pub fn push(&mut self, text: impl Into<String>) {
        self.0.push(Said {
            stage_key: None,
            text: text.into(),
        });
    }

    /// Everything said so far, in order.
    pub fn texts(&self) -> impl Iterator<Item = &str> {
        self.0.iter().map(|s| s.text.as_str())
    }

    /// Warnings, in order.
    pub fn extend<S: Into<String>>(&mut self, texts: impl IntoIterator<Item = S>) {
        texts.into_iter().for_each(|t| self.push(t));
    }

    /// The optional stage of config key `key` found nothing to do, or could not do it, because of `text`.
    pub fn stage_idle(&mut self, key: DecidedKey, text: impl Into<String>) {
        self.0.push(Said {
            stage_key: Some(key),
            text: text.into(),
        });
    }

    /// `(notes, warnings)`: a stage's idleness is a note when the protocol, not `given` (the config as
    /// the user gave it), turned that stage on.
    pub fn split(self, given: &Config) -> (Vec<String>, Vec<String>) {
        let (notes, warnings): (Vec<Said>, Vec<Said>) = self
            .0
            .into_iter()
            .partition(|s| s.stage_key.is_some_and(|k| given.protocol_decides(k)));
        let text = |v: Vec<Said>| v.into_iter().map(|s| s.text).collect();
        (text(notes), text(warnings))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::StartProtocol;

    #[test]
    fn an_idle_stage_is_a_note_only_when_the_protocol_turned_it_on() {
        let mut d = Diagnostics::default();
        d.push("a warning");
        d.stage_idle(
            DecidedKey::Chain,
            "chain.enabled: no two walks of one phone",
        );
        let (notes, warnings) = d.clone().split(&Config::default());
        assert_eq!(notes, ["chain.enabled: no two walks of one phone"]);
        assert_eq!(warnings, ["a warning"]);
        let mut asked = Config::default();
        asked.chain.enabled = Some(true);
        asked.start.protocol = StartProtocol::Anchored;
        let (notes, warnings) = d.split(&asked);
        assert!(notes.is_empty());
        assert_eq!(warnings.len(), 2);
    }
}
