//! The frame alignment stage (common start, beyond the paper): each Tango-style track's frame turned
//! into the others' by WiFi (`crate::stages::frames`).
use super::diagnostics::Diagnostics;
use super::fingerprints::Fingerprints;
use super::motion::Walks;
use crate::config::{Config, StartProtocol};
use crate::dataset::Dataset;
use crate::stages::frames::FrameAlignment;
use crate::stages::motion::uses_tango;

/// What to say when VIO frames may face different ways (common start, `[frames]` off).
const HINT: &str = "if the users' odometry frames may face different ways (a VIO session starts in a yaw of its own), `[frames] enabled = true` turns them into one frame by WiFi before the loops are gated";

/// Common start with VIO tracks (`walks`' users) and `[frames]` off: whether [`HINT`] applies.
pub(super) fn may_need(ds: &Dataset, walks: &Walks, cfg: &Config) -> bool {
    let vio = (walks.user_of_track.iter()).any(|&u| uses_tango(&ds.users[u], &cfg.motion));
    cfg.start.protocol == StartProtocol::Common && vio && !cfg.frames.enabled
}

/// A VIO frame turned by more than this against the first user's (rad, 20 degrees; VIO heading drift
/// leaves 0.02-0.05 on the demo) is called turned by the check.
const TURNED_YAW: f64 = 0.35;

/// The check matches every node's WiFi against all other tracks' (about 0.04 s for the demo's 2404
/// nodes): runs up to this many nodes have it.
const CHECK_MAX_NODES: usize = 20_000;

/// Common start with VIO tracks and `[frames]` off: the track links and the loop gates assume the VIO
/// frames face one way. WiFi measures how they face (the frame alignment, not applied); frames turned
/// against the first user's get a warning naming them and [`HINT`].
pub(super) fn check(
    ds: &Dataset,
    walks: &Walks,
    fingerprints: &Fingerprints,
    cfg: &Config,
    warnings: &mut Diagnostics,
) {
    let nodes: usize = walks.tracks.iter().map(|t| t.nodes.len()).sum();
    if !may_need(ds, walks, cfg) || walks.tracks.len() < 2 || nodes > CHECK_MAX_NODES {
        return;
    }
    let movable: Vec<bool> = (walks.user_of_track.iter())
        .map(|&u| uses_tango(&ds.users[u], &cfg.motion))
        .collect();
    let a = crate::stages::frames::align(&walks.tracks, &fingerprints.raw, &movable, &cfg.frames);
    let turned: Vec<String> = (walks.tracks.iter().zip(&a.yaws))
        .filter_map(|(t, y)| Some((t, (*y)?)))
        .filter(|(_, y)| y.abs() > TURNED_YAW)
        .map(|(t, y)| format!("{} {y:.2} rad", t.user))
        .collect();
    if !turned.is_empty() {
        let reference = a.reference.map_or("", |r| walks.tracks[r].user.as_str());
        warnings.push(format!(
            "frames: by WiFi, these users' VIO frames face other ways than {reference}'s: {}; the \
             common start's track links and the loop gates assume one frame",
            turned.join(", ")
        ));
        hint(warnings);
    }
}

/// [`HINT`], once.
pub(super) fn hint(warnings: &mut Diagnostics) {
    if !warnings.texts().any(|t| t == HINT) {
        warnings.push(HINT);
    }
}

/// Whether the frame alignment applies (`frames.enabled`, common start only; ignored with a warning
/// otherwise).
pub(super) fn applies(cfg: &Config, warnings: &mut Diagnostics) -> bool {
    if !cfg.frames.enabled {
        return false;
    }
    if cfg.start.protocol != StartProtocol::Common {
        warnings.push(format!(
            "frames.enabled applies under start.protocol = \"common\" only: ignored under {}",
            cfg.start.protocol.name()
        ));
        return false;
    }
    true
}

/// Common start (beyond the paper): the walks with each Tango-style track's frame turned into the
/// others', and by how much.
pub(super) fn align(
    ds: &Dataset,
    mut walks: Walks,
    fingerprints: &Fingerprints,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> (Walks, FrameAlignment) {
    let movable: Vec<bool> = walks
        .user_of_track
        .iter()
        .map(|&u| uses_tango(&ds.users[u], &cfg.motion))
        .collect();
    let (a, why) = crate::stages::frames::turn_tracks(
        &mut walks.tracks,
        &fingerprints.raw,
        &movable,
        &cfg.frames,
    );
    warnings.extend(why);
    (walks, a)
}
