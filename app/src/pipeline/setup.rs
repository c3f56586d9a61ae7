//! The setup stage: the start protocol a run uses (`start.protocol = "auto"` resolved by the
//! dataset), the keys it decides filled in, and the keys set that the run will not use.
use super::result::Setup;
use crate::config::{Config, StartProtocol};
use crate::dataset::Dataset;
use crate::error::{Error, Result};

/// What `given` runs `ds` with: its protocol resolved, and the keys that protocol decides filled in.
/// Both the given config and the filled one must be valid.
pub fn setup(given: &Config, ds: &Dataset) -> Result<Setup> {
    given.validate()?;
    ds.check_bssids().map_err(Error::Invalid)?;
    let (protocol, reason) = resolve(given.start.protocol, ds);
    let config = given.for_protocol(protocol);
    config.validate().map_err(|e| match e {
        Error::Options(m) => Error::Options(format!(
            "{m} (with the keys left unset as start.protocol = \"{0}\" sets them: rfslam config --protocol {0})",
            protocol.name()
        )),
        other => other,
    })?;
    Ok(Setup {
        protocol,
        reason,
        choices: given.protocol_choices(protocol),
        unused: given.unused_keys(&config, reason),
        config,
    })
}

/// The protocol to run `ds` with: `Auto` resolved by the dataset, the others as they are; with why,
/// when it was resolved.
pub fn resolve(protocol: StartProtocol, ds: &Dataset) -> (StartProtocol, Option<&'static str>) {
    if protocol != StartProtocol::Auto {
        return (protocol, None);
    }
    if !ds.walks_start_apart {
        return (
            StartProtocol::Common,
            Some("the users start together, as in the paper"),
        );
    }
    // Placing a walk on a map of anchored walks beats placing walks on each other from WiFi alone
    // (docs/MOTION.md measures both on ILC), as long as the anchored walks are enough to make a map.
    let anchored = ds
        .users
        .iter()
        .filter(|u| !u.ground_truth.is_empty())
        .count();
    if anchored == ds.users.len() {
        (
            StartProtocol::Anchored,
            Some("the walks start apart and each has a ground-truth waypoint to start at"),
        )
    } else if anchored > 0 && 2 * anchored >= ds.users.len() {
        (
                StartProtocol::Anchored,
                Some("the walks start apart and at least half have a ground-truth waypoint to start at; see start.unanchored for the others"),
            )
    } else {
        (
            StartProtocol::Unknown,
            Some("the walks start apart and fewer than half have a ground-truth waypoint"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_start_protocol_follows_the_dataset() {
        use crate::dataset::{GroundTruth, UserLog};
        let walk = |gt: bool| UserLog {
            ground_truth: if gt {
                vec![GroundTruth {
                    t: 0.0,
                    x: 1.0,
                    y: 2.0,
                }]
            } else {
                Vec::new()
            },
            ..Default::default()
        };
        let mut ds = Dataset {
            users: vec![walk(true), walk(false), walk(false)],
            ..Default::default()
        };
        let auto = StartProtocol::Auto;
        assert_eq!(crate::config::Config::default().start.protocol, auto);
        assert_eq!(resolve(auto, &ds).0, StartProtocol::Common);
        ds.walks_start_apart = true;
        // One of three walks anchored: too few for a map, so all are placed from WiFi.
        assert_eq!(resolve(auto, &ds).0, StartProtocol::Unknown);
        // Half anchored: the others are localised on their map.
        ds.users.pop();
        let (p, why) = resolve(auto, &ds);
        assert_eq!(p, StartProtocol::Anchored);
        assert!(why.unwrap().contains("at least half"), "{why:?}");
        ds.users.pop();
        assert_eq!(resolve(auto, &ds).0, StartProtocol::Anchored);
        assert!(resolve(auto, &ds).1.unwrap().contains("each has"));
        ds.users = vec![walk(false)];
        assert_eq!(resolve(auto, &ds).0, StartProtocol::Unknown);
        // A protocol that is set stays.
        assert_eq!(
            resolve(StartProtocol::Common, &ds),
            (StartProtocol::Common, None)
        );
    }
}
