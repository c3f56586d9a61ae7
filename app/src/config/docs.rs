//! What each key means, and the configuration printed as commented TOML (`rfslam config --print`).
//! A key's meaning and unit live in its field's `///` only, read here through `DocumentedFields`; a
//! key the start protocol decides gets its defaults from its row of [`super::PROTOCOL_KEYS`].
use super::*;
use documented::DocumentedFields;

/// The field doc of `field` in `T`.
fn of<T: DocumentedFields>(field: &str) -> Option<&'static str> {
    T::get_field_docs(field).ok()
}

/// The field doc of `key`: a section (`loops`), a key (`loops.gate`) or a key of a nested table
/// (`motion.tango_noise.sigma_xy0`).
pub fn field_doc(key: &str) -> Option<&'static str> {
    let mut parts = key.splitn(3, '.');
    let (section, field, sub) = (parts.next()?, parts.next(), parts.next());
    let Some(field) = field else {
        return of::<Config>(section);
    };
    if let Some(sub) = sub {
        return match (section, field) {
            ("motion", "tango_noise" | "pdr_noise") => of::<MotionNoise>(sub),
            _ => None,
        };
    }
    match section {
        "fingerprint" => of::<FingerprintConfig>(field),
        "model" => of::<ModelConfig>(field),
        "loops" => of::<LoopConfig>(field)
            .filter(|_| !matches!(field, "paper" | "consensus"))
            .or_else(|| of::<PaperLoops>(field))
            .or_else(|| of::<ConsensusLoops>(field)),
        "turning" => of::<TurningConfig>(field),
        "motion" => of::<MotionConfig>(field),
        "solver" => of::<SolverConfig>(field),
        "start" => of::<StartConfig>(field),
        "placement" => of::<PlacementConfig>(field),
        "refit" => of::<RefitConfig>(field),
        "chain" => of::<ChainConfig>(field),
        "frames" => of::<FramesConfig>(field),
        "localize" => of::<LocalizeConfig>(field),
        "trust" => of::<TrustConfig>(field),
        "floor_plan" => of::<FloorPlanConfig>(field),
        _ => None,
    }
}

/// The doc of `key` (`section.key`) as printed, with its protocol defaults when the protocol decides
/// it.
pub fn doc_of(key: &str) -> Option<String> {
    let doc = field_doc(key)?.replace('\n', " ");
    Some(match super::protocol::protocol_key(key) {
        Some(row) => format!("{doc} {}.", super::protocol::default_clause(row)),
        None => doc,
    })
}

/// `text` as TOML comment lines of at most 100 characters.
fn comment(text: &str) -> String {
    let mut out = String::new();
    let mut line = String::from("#");
    for word in text.split_whitespace() {
        if line.len() + 1 + word.len() > 100 && line.len() > 1 {
            out += &line;
            out.push('\n');
            line = String::from("#");
        }
        line.push(' ');
        line += word;
    }
    out + &line + "\n"
}

impl Config {
    /// The defaults (or this config) as TOML, each key with its meaning.
    pub fn to_commented_toml(&self) -> String {
        let mut text = toml::to_string_pretty(self).expect("config serialises");
        if self.floor_plan.is_default() {
            // Not serialised when default (see `FloorPlanConfig::is_default`), but printed.
            let section = toml::to_string_pretty(&self.floor_plan).expect("config serialises");
            text.push_str(&format!("\n[floor_plan]\n{section}"));
        }
        // Optional keys left unset do not serialise (they are the keys the start protocol decides):
        // they are listed, commented out, at the end of their table, so every key is shown where it
        // belongs. Looked up by full path: a bare key such as `enabled` is in several tables.
        let value: toml::Value = toml::from_str(&text).expect("printed config reads back");
        let present = |k: &str| {
            k.split('.')
                .try_fold(&value, |v, part| v.get(part))
                .is_some()
        };
        let unset: Vec<&str> = PROTOCOL_KEYS
            .iter()
            .map(|row| row.key.name())
            .filter(|k| !present(k))
            .collect();
        // `floor_plan.path` unset is the map-free default: listed like the protocol's unset keys.
        let plan_unset = self.floor_plan.path.is_none().then_some("floor_plan.path");
        let unset: Vec<&str> = unset.into_iter().chain(plan_unset).collect();
        let unset_in = |table: &str| -> String {
            unset
                .iter()
                .filter(|k| k.rsplit_once('.').map_or("", |(t, _)| t) == table)
                .map(|k| comment(&doc_of(k).unwrap_or_default()) + &format!("# {k} is unset\n"))
                .collect()
        };
        let mut out =
            String::from("# rfslam configuration: every key, its value and what it means.\n");
        let mut table = String::new();
        for line in text.lines() {
            let t = line.trim();
            if t.starts_with('[') {
                let name = t.trim_matches(|c| c == '[' || c == ']').to_string();
                // The table being left: its unset keys go before the blank line that ends it.
                let unset_here = unset_in(&table);
                if !unset_here.is_empty() {
                    if out.ends_with("\n\n") {
                        out.pop();
                        out += &unset_here;
                        out.push('\n');
                    } else {
                        out += &unset_here;
                    }
                }
                table = name;
            }
            let key = t.split('=').next().unwrap_or("").trim();
            let full = if t.starts_with('[') {
                table.clone()
            } else {
                format!("{table}.{key}")
            };
            if let Some(doc) = doc_of(&full) {
                out += &comment(&doc);
            }
            out += line;
            out.push('\n');
        }
        out += &unset_in(&table);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// Every key a config can hold: the printed ones and the protocol-decided ones left unset.
    fn every_key(c: &Config) -> Vec<String> {
        let value: toml::Value = toml::from_str(&toml::to_string(c).unwrap()).unwrap();
        let mut keys: Vec<String> = PROTOCOL_KEYS.iter().map(|r| r.key.name().into()).collect();
        for (section, table) in value.as_table().unwrap() {
            keys.push(section.clone());
            for (key, v) in table.as_table().unwrap() {
                keys.push(format!("{section}.{key}"));
                if let (Some(sub), "tango_noise" | "pdr_noise") = (v.as_table(), key.as_str()) {
                    keys.extend(sub.keys().map(|s| format!("{section}.{key}.{s}")));
                }
            }
        }
        keys.sort();
        keys.dedup();
        keys
    }

    #[test]
    fn printed_defaults_document_every_key_and_read_back() {
        let c = Config::default();
        let text = c.to_commented_toml();
        let keys = every_key(&c);
        assert!(keys.len() > 100, "{}", keys.len());
        for k in &keys {
            let doc = doc_of(k).unwrap_or_else(|| panic!("{k} has no documentation"));
            assert!(doc.len() > 10, "{k}: {doc:?}");
            let first = doc.split_whitespace().take(6).collect::<Vec<_>>().join(" ");
            assert!(text.contains(&first), "{k}: {first:?} not printed");
        }
        assert_eq!(Config::parse(&text, Path::new("x.toml")).unwrap(), c);
        // Tables that are printed are not also listed as unset; options that are unset are.
        assert!(!text.contains("# motion.step_length is unset"), "{text}");
        assert!(text.contains("# loops.pair_cap is unset"), "{text}");
        // Each unset key is listed in its own table, not after the last one.
        let at = |s: &str| text.find(s).unwrap();
        assert!(at("[loops]") < at("# loops.pair_cap is unset"));
        assert!(at("# loops.pair_cap is unset") < at("[turning]"));
        assert!(at("[solver]") < at("# solver.loop_loss is unset"));
        assert!(at("# solver.loop_loss is unset") < at("[start]"));
        // A unit is part of a meaning.
        assert!(doc_of("loops.max_distance").unwrap().contains(", m"));
        assert!(doc_of("fingerprint.rss_threshold").unwrap().contains("dBm"));
        assert!(doc_of("motion.tango_noise.sigma_xy0")
            .unwrap()
            .contains("metres"));
        assert!(text
            .lines()
            .all(|l| !l.starts_with('#') || l.len() <= 100 || !l.contains(' ')));
    }
}
