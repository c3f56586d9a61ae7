//! The keys the start protocol decides: each one row of [`PROTOCOL_KEYS`], which fills a config for a
//! protocol, lists what a run chose otherwise than the paper, documents each key's defaults and tells a
//! stage's notes from its warnings. Under the common start and `unknown` most take the paper's values;
//! walks anchored at a waypoint each (crowdsourced walks, which the paper does not treat) get the
//! beyond-the-paper methods that made the best anchored maps (`docs/PROTOCOLS.md`).
use super::{Config, LoopMethod, RssWeighting, StartProtocol};

/// A key the start protocol decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecidedKey {
    /// `motion.building_axes`.
    BuildingAxes,
    /// `refit.enabled`.
    Refit,
    /// `chain.enabled`.
    Chain,
    /// `fingerprint.weighting`.
    Weighting,
    /// `fingerprint.rss_threshold`.
    RssThreshold,
    /// `loops.method`.
    LoopMethod,
    /// `loops.pair_cap`.
    PairCap,
    /// `solver.loop_loss`.
    LoopLoss,
    /// `trust.fallback`.
    TrustFallback,
}

impl DecidedKey {
    /// `section.key`, as the config spells it.
    pub fn name(self) -> &'static str {
        match self {
            DecidedKey::BuildingAxes => "motion.building_axes",
            DecidedKey::Refit => "refit.enabled",
            DecidedKey::Chain => "chain.enabled",
            DecidedKey::Weighting => "fingerprint.weighting",
            DecidedKey::RssThreshold => "fingerprint.rss_threshold",
            DecidedKey::LoopMethod => "loops.method",
            DecidedKey::PairCap => "loops.pair_cap",
            DecidedKey::LoopLoss => "solver.loop_loss",
            DecidedKey::TrustFallback => "trust.fallback",
        }
    }

    /// Its row of [`PROTOCOL_KEYS`].
    pub fn row(self) -> &'static ProtocolKey {
        PROTOCOL_KEYS
            .iter()
            .find(|r| r.key == self)
            .expect("every decided key has a row")
    }
}

/// One protocol-decided key.
pub struct ProtocolKey {
    /// The key.
    pub key: DecidedKey,
    /// Whether a config leaves it unset (the protocol then decides).
    pub unset: fn(&Config) -> bool,
    /// Sets it, if unset, to the protocol's value.
    pub fill: fn(&mut Config, StartProtocol),
    /// Its value in a filled config, as printed.
    pub show: fn(&Config) -> String,
    /// A method (beyond the paper under some protocol), rather than a policy of how the protocol weighs
    /// edges: `with_papers_methods` gives methods the paper's value and leaves policies to the protocol.
    pub method: bool,
}

/// The anchored protocol's RSS threshold, dBm: the localisation's fingerprints (`docs/PROTOCOLS.md`).
pub const ANCHORED_RSS_THRESHOLD: f64 = -80.0;

fn crowd(p: StartProtocol) -> bool {
    matches!(p, StartProtocol::Anchored | StartProtocol::Seeded)
}

/// Every protocol-decided key, in the order runs list them.
pub const PROTOCOL_KEYS: &[ProtocolKey] = &[
    ProtocolKey {
        key: DecidedKey::BuildingAxes,
        unset: |c| c.motion.building_axes.is_none(),
        fill: |c, p| {
            c.motion.building_axes.get_or_insert(crowd(p));
        },
        show: |c| c.motion.snaps_to_axes().to_string(),
        method: true,
    },
    ProtocolKey {
        key: DecidedKey::Refit,
        unset: |c| c.refit.enabled.is_none(),
        fill: |c, p| {
            c.refit.enabled.get_or_insert(crowd(p));
        },
        show: |c| c.refit.is_enabled().to_string(),
        method: true,
    },
    ProtocolKey {
        key: DecidedKey::Chain,
        unset: |c| c.chain.enabled.is_none(),
        fill: |c, p| {
            c.chain.enabled.get_or_insert(crowd(p));
        },
        show: |c| c.chain.is_enabled().to_string(),
        method: true,
    },
    ProtocolKey {
        key: DecidedKey::Weighting,
        unset: |c| c.fingerprint.weighting.is_none(),
        fill: |c, p| {
            let w = if crowd(p) {
                RssWeighting::Offset
            } else {
                RssWeighting::Raw
            };
            c.fingerprint.weighting.get_or_insert(w);
        },
        show: |c| c.fingerprint.weighting().name().to_string(),
        method: true,
    },
    ProtocolKey {
        key: DecidedKey::RssThreshold,
        unset: |c| c.fingerprint.rss_threshold.is_none(),
        fill: |c, p| {
            let t = if crowd(p) {
                ANCHORED_RSS_THRESHOLD
            } else {
                super::FingerprintConfig::PAPER_THRESHOLD
            };
            c.fingerprint.rss_threshold.get_or_insert(t);
        },
        show: |c| c.fingerprint.threshold().to_string(),
        method: true,
    },
    // Anchored walks' dead reckoning puts two walks' nodes within a few metres of where they are: a
    // gate there is what makes real WiFi loops right (docs/LOOPS.md). Without anchors there is none.
    ProtocolKey {
        key: DecidedKey::LoopMethod,
        unset: |c| c.loops.method.is_none(),
        fill: |c, p| {
            let m = if crowd(p) {
                LoopMethod::Consensus
            } else {
                LoopMethod::Paper
            };
            c.loops.method.get_or_insert(m);
        },
        show: |c| c.loops.method().name().to_string(),
        method: true,
    },
    // Each walk's prior holds it and loops only refine: the loops of one pair of walks share one
    // loop's information. Under `unknown` the loops are what holds the walks together, and capping
    // them loosened the simulated crowds.
    ProtocolKey {
        key: DecidedKey::PairCap,
        unset: |c| c.loops.pair_cap.is_none(),
        fill: |c, p| {
            if crowd(p) {
                c.loops.pair_cap.get_or_insert(1.0);
            }
        },
        show: |c| {
            c.loops
                .pair_cap
                .map_or("no limit".into(), |v| v.to_string())
        },
        method: false,
    },
    // Walks that start apart are joined by WiFi alone, which can be wrong outright.
    ProtocolKey {
        key: DecidedKey::LoopLoss,
        unset: |c| c.solver.loop_loss.is_none(),
        fill: |c, p| {
            if crowd(p) || p == StartProtocol::Unknown {
                let l = c.placement.loop_loss;
                c.solver.loop_loss.get_or_insert(l);
            }
        },
        show: |c| {
            c.solver.loop_loss.map_or("none".into(), |l| {
                rfslam_graph::robust::RobustLoss::to_string(&l)
            })
        },
        method: false,
    },
    ProtocolKey {
        key: DecidedKey::TrustFallback,
        unset: |c| c.trust.fallback.is_none(),
        fill: |c, p| {
            // Anchors bound the drift, and on the shared floors the check cannot see what the loops
            // gain (site1/F4: held-out cost 359.2 against 354.6 while the RMSE falls 4.48 -> 3.85 m).
            c.trust.fallback.get_or_insert(!crowd(p));
        },
        show: |c| c.trust.falls_back().to_string(),
        method: false,
    },
];

/// The row of the key named `key` (`section.key`), if the protocol decides it.
pub fn protocol_key(key: &str) -> Option<&'static ProtocolKey> {
    PROTOCOL_KEYS.iter().find(|k| k.key.name() == key)
}

/// `absent: the start protocol's default (start.protocol = anchored: -80; common and unknown: -70,
/// the paper's)`: what the docs say of a protocol-decided key, from its row.
pub fn default_clause(row: &ProtocolKey) -> String {
    let order = [
        StartProtocol::Anchored,
        StartProtocol::Common,
        StartProtocol::Unknown,
    ];
    let mut groups: Vec<(Vec<StartProtocol>, String)> = Vec::new();
    for p in order {
        let v = (row.show)(&Config::default().for_protocol(p));
        match groups.iter_mut().find(|(_, g)| *g == v) {
            Some((ps, _)) => ps.push(p),
            None => groups.push((vec![p], v)),
        }
    }
    let parts: Vec<String> = groups
        .iter()
        .map(|(ps, v)| {
            let names: Vec<&str> = ps.iter().map(|p| p.name()).collect();
            let paper = if ps.contains(&StartProtocol::Common) {
                ", the paper's"
            } else {
                ""
            };
            format!("{}: {v}{paper}", names.join(" and "))
        })
        .collect();
    format!(
        "Absent: the start protocol's default (start.protocol = {})",
        parts.join("; ")
    )
}

impl Config {
    /// The configuration a run uses under `protocol`: every protocol-decided key left unset takes that
    /// protocol's value; a key the config sets is kept.
    pub fn for_protocol(&self, protocol: StartProtocol) -> Config {
        let mut c = self.clone();
        for row in PROTOCOL_KEYS {
            (row.fill)(&mut c, protocol);
        }
        c.start.protocol = protocol;
        c
    }

    /// The same configuration with the paper's value for every method it leaves unset (the policies
    /// left to its protocol, as a run fills them): the paper's graph whatever the protocol, as
    /// `configs/anchored.toml` pins it.
    pub fn with_papers_methods(&self) -> Config {
        let mut c = self.clone();
        for row in PROTOCOL_KEYS.iter().filter(|r| r.method) {
            (row.fill)(&mut c, StartProtocol::Common);
        }
        c
    }

    /// The methods this config leaves unset that `protocol` sets otherwise than the paper, as
    /// `key = value`.
    pub fn protocol_choices(&self, protocol: StartProtocol) -> Vec<String> {
        let mut paper = self.with_papers_methods();
        paper.start.protocol = protocol;
        let (ours, paper) = (self.for_protocol(protocol), paper.for_protocol(protocol));
        PROTOCOL_KEYS
            .iter()
            .filter(|row| row.method && (row.unset)(self))
            .filter_map(|row| {
                let (a, b) = ((row.show)(&ours), (row.show)(&paper));
                (a != b).then(|| format!("{} = {a}", row.key.name()))
            })
            .collect()
    }

    /// Whether the protocol, not this config, decides `key`: what makes a stage that `key` turned on
    /// and that found nothing to do say so as a note rather than a warning.
    pub fn protocol_decides(&self, key: DecidedKey) -> bool {
        (key.row().unset)(self)
    }
}

#[cfg(test)]
mod tests {
    use super::super::FingerprintConfig;
    use super::*;
    use rfslam_graph::robust::RobustLoss;
    use std::path::Path;

    #[test]
    fn anchored_walks_default_to_the_best_measured_methods_and_keep_what_the_config_sets() {
        let anchored = Config::default().for_protocol(StartProtocol::Anchored);
        assert_eq!(anchored.start.protocol, StartProtocol::Anchored);
        assert_eq!(
            anchored.fingerprint,
            FingerprintConfig::new(ANCHORED_RSS_THRESHOLD, RssWeighting::Offset)
        );
        assert_eq!(anchored.motion.building_axes, Some(true));
        assert_eq!(
            (anchored.refit.enabled, anchored.chain.enabled),
            (Some(true), Some(true))
        );
        assert_eq!(
            Config::default().protocol_choices(StartProtocol::Anchored),
            [
                "motion.building_axes = true",
                "refit.enabled = true",
                "chain.enabled = true",
                "fingerprint.weighting = offset",
                "fingerprint.rss_threshold = -80",
                "loops.method = consensus",
            ]
        );
        assert!(Config::default()
            .protocol_choices(StartProtocol::Common)
            .is_empty());
        assert!(Config::default()
            .protocol_choices(StartProtocol::Unknown)
            .is_empty());
        // What the file says is kept, and only that.
        let read = Config::parse(
            "[fingerprint]\nrss_threshold = -75.0\n[refit]\nenabled = false\n",
            Path::new("c.toml"),
        )
        .unwrap();
        let c = read.for_protocol(StartProtocol::Anchored);
        assert_eq!(
            c.fingerprint,
            FingerprintConfig::new(-75.0, RssWeighting::Offset)
        );
        assert_eq!(
            (c.refit.enabled, c.chain.enabled),
            (Some(false), Some(true))
        );
        assert_eq!(
            read.protocol_choices(StartProtocol::Anchored),
            [
                "motion.building_axes = true",
                "chain.enabled = true",
                "fingerprint.weighting = offset",
                "loops.method = consensus",
            ]
        );
        assert!(
            read.protocol_decides(DecidedKey::Chain) && !read.protocol_decides(DecidedKey::Refit)
        );
        assert!(protocol_key("loops.similarity_threshold").is_none());
        // Resolving twice changes nothing; a resolved config prints and reads back as itself.
        assert_eq!(c.for_protocol(StartProtocol::Common), {
            let mut d = c.clone();
            d.start.protocol = StartProtocol::Common;
            d
        });
        assert_eq!(
            Config::parse(&c.to_commented_toml(), Path::new("p.toml")).unwrap(),
            c
        );
        // The paper's methods whatever the protocol; the protocol's policies as it fills them.
        let mut anchored = Config::default();
        anchored.start.protocol = StartProtocol::Anchored;
        let paper = anchored.with_papers_methods();
        assert_eq!(
            paper.fingerprint,
            FingerprintConfig::new(FingerprintConfig::PAPER_THRESHOLD, RssWeighting::Raw)
        );
        assert_eq!(paper.solver.loop_loss, None);
        let run = paper.for_protocol(StartProtocol::Anchored);
        assert_eq!(run.solver.loop_loss, Some(RobustLoss::Cauchy(1.0)));
        assert_eq!(run.loops.pair_cap, Some(1.0));
    }

    #[test]
    fn loop_loss_defaults_by_protocol_and_switches_off() {
        let parse = |t: &str| Config::parse(t, Path::new("c.toml")).unwrap();
        let loss = |c: &Config, p| c.for_protocol(p).loop_loss();
        assert_eq!(loss(&parse(""), StartProtocol::Common), None);
        assert_eq!(
            loss(&parse(""), StartProtocol::Anchored),
            Some(RobustLoss::Cauchy(1.0))
        );
        let set = parse("[placement.loop_loss]\nloss = \"huber\"\nscale = 2.0\n");
        assert_eq!(
            loss(&set, StartProtocol::Unknown),
            Some(RobustLoss::Huber(2.0))
        );
        for off in [
            "[solver.loop_loss]\nloss = \"none\"\n",
            "[placement.loop_loss]\nloss = \"none\"\n",
        ] {
            assert_eq!(loss(&parse(off), StartProtocol::Anchored), None, "{off}");
        }
        let mine = parse("[solver.loop_loss]\nloss = \"huber\"\nscale = 0.5\n");
        assert_eq!(
            loss(&mine, StartProtocol::Common),
            Some(RobustLoss::Huber(0.5))
        );
    }

    #[test]
    fn the_docs_of_a_protocol_key_come_from_its_row() {
        let row = protocol_key("fingerprint.rss_threshold").unwrap();
        assert_eq!(
            default_clause(row),
            "Absent: the start protocol's default (start.protocol = anchored: -80; common and unknown: -70, the paper's)"
        );
        assert_eq!(
            default_clause(protocol_key("solver.loop_loss").unwrap()),
            "Absent: the start protocol's default (start.protocol = anchored and unknown: cauchy:1; common: none, the paper's)"
        );
    }
}
