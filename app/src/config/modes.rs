//! Keys whose use depends on a mode or the start protocol: a key the config sets that the run will not
//! use is said in a warning naming the key, what is in use instead, and who chose that. One row per
//! group of such keys ([`MODE_KEYS`]); a key is "set" when it differs from its default.
use super::{
    Config, DecidedKey, LoopMethod, MotionSource, RssWeighting, StartProtocol, Unanchored,
};

/// What decides whether a group of keys is in use.
#[derive(Clone, Copy, Debug)]
pub enum Decider {
    /// The start protocol (`start.protocol`).
    Protocol,
    /// A key the start protocol decides unless the config sets it.
    Decided(DecidedKey),
    /// A key only the config sets, by its name.
    Key(&'static str),
}

impl Decider {
    fn name(self) -> &'static str {
        match self {
            Decider::Protocol => "start.protocol",
            Decider::Decided(k) => k.name(),
            Decider::Key(k) => k,
        }
    }
}

/// A group of keys used only in some modes.
pub struct ModeKeys {
    /// `section.key`s, or `section.*` for every key of a section but those named in `except`.
    pub keys: &'static [&'static str],
    /// Keys of a `section.*` the row does not cover.
    pub except: &'static [&'static str],
    /// Whether the run uses them: from the config as given and as resolved for its protocol.
    pub in_use: fn(&Config, &Config) -> bool,
    /// What the run does instead, said of the resolved config.
    pub instead: fn(&Config) -> String,
    /// What decides (its chooser is named when the protocol set it).
    pub decided_by: Decider,
}

/// Unknown starts that localise the walks the pair offsets leave out.
fn localizes_rest(r: &Config) -> bool {
    r.start.protocol == StartProtocol::Unknown && r.placement.localize_margin.is_finite()
}

fn rest_instead(r: &Config) -> String {
    match r.start.protocol {
        StartProtocol::Unknown => "this run's placement.localize_margin is inf".into(),
        _ => protocol(r),
    }
}

/// Whether walks are anchored at waypoints (anchored, and the seeded protocol's rounds).
fn anchors(r: &Config) -> bool {
    matches!(
        r.start.protocol,
        StartProtocol::Anchored | StartProtocol::Seeded
    )
}

/// Whether walks start apart (anchored, seeded or unknown).
fn apart(r: &Config) -> bool {
    anchors(r) || r.start.protocol == StartProtocol::Unknown
}

fn protocol(c: &Config) -> String {
    format!("this run's start.protocol is {}", c.start.protocol.name())
}

/// Every mode-dependent group of keys.
pub const MODE_KEYS: &[ModeKeys] = &[
    ModeKeys {
        keys: &["trust.*"],
        except: &["trust.enabled"],
        in_use: |_, r| r.trust.enabled,
        instead: |_| "this run's trust.enabled is false".into(),
        decided_by: Decider::Key("trust.enabled"),
    },
    ModeKeys {
        keys: &[
            "loops.similarity_threshold",
            "loops.max_distance",
            "loops.max_heading_difference",
            "loops.max_per_node",
        ],
        except: &[],
        in_use: |_, r| r.loops.method() == LoopMethod::Paper,
        instead: |r| format!("this run's loops.method is {}", r.loops.method().name()),
        decided_by: Decider::Decided(DecidedKey::LoopMethod),
    },
    ModeKeys {
        keys: &[
            "loops.gate",
            "loops.smoothing",
            "loops.min_similarity",
            "loops.consensus_radius",
            "loops.min_inlier_nodes",
            "loops.variance_scale",
            "loops.parallel_angle",
            "loops.along_scale",
            "loops.across_scale",
        ],
        except: &[],
        in_use: |_, r| r.loops.method() == LoopMethod::Consensus,
        instead: |r| format!("this run's loops.method is {}", r.loops.method().name()),
        decided_by: Decider::Decided(DecidedKey::LoopMethod),
    },
    ModeKeys {
        keys: &[
            "loops.link_tracks",
            "start.link_heading_variance",
            "start.link_heading_variance_vio",
            "start.link_xy_variance",
        ],
        except: &[],
        in_use: |_, r| r.start.protocol == StartProtocol::Common,
        instead: protocol,
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        keys: &["placement.*"],
        except: &["placement.loop_loss", "placement.localize_matched"],
        in_use: |_, r| r.start.protocol == StartProtocol::Unknown,
        instead: protocol,
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        keys: &["placement.loop_loss"],
        except: &[],
        in_use: |g, r| g.solver.loop_loss.is_none() && apart(r),
        instead: |r| match apart(r) {
            true => "solver.loop_loss is set, and it wins".into(),
            false => protocol(r),
        },
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        // Seeded rounds always localise the walks not yet placed.
        keys: &["start.unanchored"],
        except: &[],
        in_use: |_, r| r.start.protocol == StartProtocol::Anchored,
        instead: protocol,
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        keys: &["start.anchor_xy_variance"],
        except: &[],
        in_use: |_, r| anchors(r),
        instead: protocol,
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        keys: &[
            "start.seed_walks",
            "start.seed_fraction",
            "start.seed_draw",
            "start.grow_margin",
            "start.grow_inside",
            "start.grow_rounds",
            "start.grow_matched",
        ],
        except: &[],
        in_use: |_, r| r.start.protocol == StartProtocol::Seeded,
        instead: protocol,
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        // Unknown starts localise the walks the pair offsets leave out, and grow the same way.
        keys: &["start.placed_xy_variance"],
        except: &[],
        in_use: |_, r| r.start.protocol == StartProtocol::Seeded || localizes_rest(r),
        instead: rest_instead,
        decided_by: Decider::Key("placement.localize_margin"),
    },
    ModeKeys {
        keys: &["placement.localize_matched"],
        except: &[],
        in_use: |_, r| localizes_rest(r),
        instead: rest_instead,
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        keys: &["start.anchor_heading_variance"],
        except: &[],
        in_use: |_, r| apart(r),
        instead: protocol,
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        keys: &["localize.*"],
        except: &[],
        in_use: |_, r| {
            r.start.protocol == StartProtocol::Seeded
                || localizes_rest(r)
                || (r.start.protocol == StartProtocol::Anchored
                    && r.start.unanchored == Unanchored::Localize)
        },
        instead: |r| match r.start.protocol {
            StartProtocol::Anchored => "this run's start.unanchored is leave_out".into(),
            StartProtocol::Unknown => rest_instead(r),
            _ => format!("{} (`rfslam localize` uses them)", protocol(r)),
        },
        decided_by: Decider::Protocol,
    },
    ModeKeys {
        keys: &["chain.*"],
        except: &["chain.enabled"],
        in_use: |_, r| r.chain.is_enabled() && anchors(r),
        instead: |r| match r.chain.is_enabled() {
            false => "this run's chain.enabled is false".into(),
            true => protocol(r),
        },
        decided_by: Decider::Decided(DecidedKey::Chain),
    },
    ModeKeys {
        keys: &["refit.*"],
        except: &["refit.enabled"],
        in_use: |_, r| r.refit.is_enabled(),
        instead: |_| "this run's refit.enabled is false".into(),
        decided_by: Decider::Decided(DecidedKey::Refit),
    },
    ModeKeys {
        keys: &["frames.*"],
        except: &["frames.enabled"],
        in_use: |_, r| r.frames.enabled && r.start.protocol == StartProtocol::Common,
        instead: |r| match r.frames.enabled {
            false => "this run's frames.enabled is false".into(),
            true => protocol(r),
        },
        decided_by: Decider::Key("frames.enabled"),
    },
    ModeKeys {
        keys: &["turning.*"],
        except: &["turning.enabled"],
        in_use: |_, r| r.turning.enabled,
        instead: |_| "this run's turning.enabled is false".into(),
        decided_by: Decider::Key("turning.enabled"),
    },
    ModeKeys {
        keys: &["motion.axis_gate", "motion.axis_min_strength"],
        except: &[],
        in_use: |_, r| r.motion.snaps_to_axes(),
        instead: |_| "this run's motion.building_axes is false".into(),
        decided_by: Decider::Decided(DecidedKey::BuildingAxes),
    },
    ModeKeys {
        keys: &["motion.scale_sigma"],
        except: &[],
        in_use: |_, r| r.motion.estimate_scale,
        instead: |_| "this run's motion.estimate_scale is false".into(),
        decided_by: Decider::Key("motion.estimate_scale"),
    },
    ModeKeys {
        keys: &["motion.tango_noise"],
        except: &[],
        in_use: |_, r| r.motion.source != MotionSource::Step,
        instead: |_| "this run's motion.source is step".into(),
        decided_by: Decider::Key("motion.source"),
    },
    ModeKeys {
        keys: &["motion.step_length", "motion.pdr_noise"],
        except: &[],
        in_use: |_, r| r.motion.source != MotionSource::Tango,
        instead: |_| "this run's motion.source is tango".into(),
        decided_by: Decider::Key("motion.source"),
    },
    ModeKeys {
        keys: &["fingerprint.offset_floor"],
        except: &[],
        in_use: |_, r| r.fingerprint.weighting() == RssWeighting::Offset,
        instead: |r| {
            format!(
                "this run's fingerprint.weighting is {}",
                r.fingerprint.weighting().name()
            )
        },
        decided_by: Decider::Decided(DecidedKey::Weighting),
    },
];

impl ModeKeys {
    fn covers(&self, key: &str) -> bool {
        !self.except.contains(&key)
            && self.keys.iter().any(|k| match k.strip_suffix('*') {
                Some(section) => key.starts_with(section),
                None => *k == key,
            })
    }
}

impl Config {
    /// The `section.key`s whose values differ from the defaults, sorted.
    pub fn set_keys(&self) -> Vec<String> {
        let value = |c: &Config| toml::Value::try_from(c).expect("config serialises");
        let (mine, default) = (value(self), value(&Config::default()));
        let mut out = Vec::new();
        for (section, table) in mine.as_table().into_iter().flatten() {
            for (key, v) in table.as_table().into_iter().flatten() {
                if default.get(section).and_then(|t| t.get(key)) != Some(v) {
                    out.push(format!("{section}.{key}"));
                }
            }
        }
        out
    }

    /// Warnings for the keys this config (as given) sets that a run of `resolved` (this config for its
    /// protocol) does not use: each names the keys, what the run does instead and who chose that.
    /// `reason` is why `start.protocol = "auto"` chose the protocol, when it did.
    pub fn unused_keys(&self, resolved: &Config, reason: Option<&str>) -> Vec<String> {
        let set = self.set_keys();
        let mut out = Vec::new();
        for row in MODE_KEYS {
            if (row.in_use)(self, resolved) {
                continue;
            }
            let keys: Vec<&str> = set
                .iter()
                .map(String::as_str)
                .filter(|k| row.covers(k))
                .collect();
            if keys.is_empty() {
                continue;
            }
            let chooser = match (row.decided_by, self.start.protocol, reason) {
                (Decider::Protocol, StartProtocol::Auto, Some(why)) => {
                    format!(" (start.protocol = \"auto\" chose it: {why})")
                }
                (Decider::Decided(k), ..) if self.protocol_decides(k) => format!(
                    " (start.protocol {} sets it; set {} yourself to choose)",
                    resolved.start.protocol.name(),
                    row.decided_by.name()
                ),
                _ => String::new(),
            };
            let (verb, they) = if keys.len() == 1 {
                ("is", "it changes")
            } else {
                ("are", "they change")
            };
            out.push(format!(
                "{} {verb} set but not used, so {they} nothing: {}{chooser}",
                keys.join(", "),
                (row.instead)(resolved),
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn parse(text: &str) -> Config {
        Config::parse(text, Path::new("c.toml")).unwrap()
    }

    #[test]
    fn a_key_of_the_loop_method_not_in_use_is_a_warning_naming_it_and_why() {
        let given = parse("[loops]\nsimilarity_threshold = 0.8\nmax_distance = 30.0\n");
        assert_eq!(
            given.set_keys(),
            ["loops.max_distance", "loops.similarity_threshold"]
        );
        let anchored = given.for_protocol(StartProtocol::Anchored);
        let w = given.unused_keys(&anchored, None);
        assert_eq!(
            w,
            ["loops.max_distance, loops.similarity_threshold are set but not used, so they change nothing: this run's loops.method is consensus (start.protocol anchored sets it; set loops.method yourself to choose)"]
        );
        // Under the paper's protocol they are used.
        let common = given.for_protocol(StartProtocol::Common);
        assert!(given.unused_keys(&common, None).is_empty());
        // A method the config chooses itself names no protocol.
        let own = parse("[loops]\nmethod = \"paper\"\ngate = 3.0\n");
        let w = own.unused_keys(&own.for_protocol(StartProtocol::Anchored), None);
        assert_eq!(
            w,
            ["loops.gate is set but not used, so it changes nothing: this run's loops.method is paper"]
        );
    }

    #[test]
    fn protocol_dependent_sections_warn_too() {
        let given = parse(
            "[placement]\nmin_inliers = 5\n[refit]\nenabled = false\ndamping = 0.7\n[motion]\nsource = \"tango\"\n[motion.step_length]\nmodel = \"fixed\"\nmetres = 0.6\n",
        );
        let auto_reason =
            Some("the walks start apart and each has a ground-truth waypoint to start at");
        let w = given.unused_keys(&given.for_protocol(StartProtocol::Anchored), None);
        assert_eq!(w.len(), 3, "{w:?}");
        assert_eq!(
            w[0],
            "placement.min_inliers is set but not used, so it changes nothing: this run's start.protocol is anchored"
        );
        assert!(
            w[1].starts_with("refit.damping is set") && w[1].ends_with("refit.enabled is false"),
            "{w:?}"
        );
        assert!(
            w[2].starts_with("motion.step_length is set")
                && w[2].contains("motion.source is tango"),
            "{w:?}"
        );
        let mut auto = given.clone();
        auto.start.protocol = StartProtocol::Auto;
        let w = auto.unused_keys(&auto.for_protocol(StartProtocol::Anchored), auto_reason);
        assert!(w[0].ends_with("(start.protocol = \"auto\" chose it: the walks start apart and each has a ground-truth waypoint to start at)"), "{w:?}");
        // The localised walks' share under unknown starts; the seeded growth's elsewhere.
        let grown = parse("[start]\ngrow_matched = 0.5\n[placement]\nlocalize_matched = 0.5\n");
        let w = grown.unused_keys(&grown.for_protocol(StartProtocol::Unknown), None);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].starts_with("start.grow_matched is set"), "{w:?}");
        let w = grown.unused_keys(&grown.for_protocol(StartProtocol::Anchored), None);
        assert!(
            w.iter()
                .any(|w| w.starts_with("placement.localize_matched is set")
                    && w.ends_with("start.protocol is anchored")),
            "{w:?}"
        );
        // The defaults set nothing.
        let d = Config::default();
        for p in [
            StartProtocol::Common,
            StartProtocol::Anchored,
            StartProtocol::Unknown,
        ] {
            assert!(d.unused_keys(&d.for_protocol(p), None).is_empty(), "{p:?}");
        }
    }
}
