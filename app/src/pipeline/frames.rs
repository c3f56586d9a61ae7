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
pub(super) const HINT: &str = "if the users' odometry frames may face different ways (a VIO session starts in a yaw of its own), `[frames] enabled = true` turns them into one frame by WiFi before the loops are gated";

/// Common start with VIO tracks and `[frames]` off: whether `cfg` and `ds` call for [`HINT`].
pub(super) fn may_need(ds: &Dataset, cfg: &Config) -> bool {
    let vio = ds.users.iter().any(|u| uses_tango(u, &cfg.motion));
    cfg.start.protocol == StartProtocol::Common && vio && !cfg.frames.enabled
}

/// After the trust check: an estimate its loops do not confirm, from VIO tracks held to one frame at
/// the start, may come from frames that face different ways; the run says so (once).
pub(super) fn hint_if_untrusted(
    ds: &Dataset,
    cfg: &Config,
    trusted: Option<bool>,
    warnings: &mut Diagnostics,
) {
    if trusted == Some(false) && may_need(ds, cfg) && !warnings.texts().any(|t| t == HINT) {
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
