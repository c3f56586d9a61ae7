//! The motion stage: one track per walk (Tango-style poses or the step counter), each moved onto its
//! anchor under anchored starts, its headings snapped to the building axes when asked for.
use super::diagnostics::Diagnostics;
use super::result::Motion;
use crate::config::{Config, DecidedKey, StartProtocol, Unanchored};
use crate::dataset::{Dataset, UserLog};
use crate::error::{Error, Result};
use crate::stages::motion::{uses_tango, walk_track, BuildingAxes, Track};
use rayon::prelude::*;

/// The walks the later stages work on.
pub(super) struct Walks {
    pub tracks: Vec<Track>,
    /// Index into the dataset's users of each track.
    pub user_of_track: Vec<usize>,
    /// Anchored starts: the unanchored walks, with no waypoint (dataset user, track from the origin),
    /// which wait for the anchored walks' map to be localised on; unknown starts: the walks the pair
    /// offsets left out, which wait for the placed walks' map.
    pub unanchored: Vec<(usize, Track)>,
    /// With building axes: the tracks with the compass as measured, for the raw baseline.
    pub measured: Option<Vec<Track>>,
    pub axes: Option<BuildingAxes>,
}

impl Walks {
    /// Each track's user log.
    pub fn logs<'a>(&self, ds: &'a Dataset) -> Vec<&'a UserLog> {
        ds.logs_of(&self.user_of_track)
    }
}

impl From<Walks> for Motion {
    fn from(w: Walks) -> Motion {
        Motion {
            tracks: w.tracks,
            user_of_track: w.user_of_track,
            axes: w.axes,
        }
    }
}

/// Every usable user's track. Users without scans or motion are left out with a warning; an error when
/// none is left.
pub(super) fn build(ds: &Dataset, cfg: &Config, warnings: &mut Diagnostics) -> Result<Walks> {
    let anchored = cfg.start.protocol == StartProtocol::Anchored;
    let built: Vec<Result<Track>> = ds
        .users
        .par_iter()
        .map(|u| walk_track(u, &cfg.motion, anchored, None))
        .collect();
    let mut tracks = Vec::new();
    let mut user_of_track = Vec::new();
    // Anchored starts: walks with no waypoint wait for the anchored walks' map.
    let mut waiting = Vec::new();
    for (k, r) in built.into_iter().enumerate() {
        let u = &ds.users[k];
        if cfg.start.protocol == StartProtocol::Anchored
            && cfg.start.unanchored == Unanchored::Localize
            && u.ground_truth.is_empty()
        {
            waiting.push(k);
            continue;
        }
        match r {
            Ok(tr) if tr.nodes.len() >= 2 => {
                warnings.extend(tr.warnings.iter().cloned());
                tracks.push(tr);
                user_of_track.push(k);
            }
            Ok(_) => warnings.push(format!(
                "{}: fewer than two scans with motion: user left out",
                ds.users[k].name
            )),
            Err(e) => warnings.push(format!("{}: user left out: {e}", ds.users[k].name)),
        }
    }
    let unanchored = unanchored_tracks(ds, &waiting, cfg, warnings);
    if tracks.is_empty() && waiting.len() == ds.users.len() {
        return Err(Error::Invalid(format!(
            "{}: start.protocol = \"anchored\", but none of the {} walk(s) has a ground-truth waypoint to anchor it at (walks without one are localised on the anchored walks' map, so some must have one; start.protocol = \"unknown\" places walks from WiFi alone)",
            ds.source.display(),
            waiting.len()
        )));
    }
    if tracks.is_empty() {
        // Why the users were left out is the error's substance: the first reason, and how many more.
        let said: Vec<&str> = warnings.texts().collect();
        let why = match said.as_slice() {
            [] => String::new(),
            [only] => format!(" ({only})"),
            [first, rest @ ..] => format!(" ({first}; and {} more user(s) left out)", rest.len()),
        };
        return Err(Error::Invalid(format!(
            "{}: no user has both WiFi scans and motion{why}",
            ds.source.display()
        )));
    }
    let (axes, measured) = snap_to_axes(ds, &mut tracks, &user_of_track, cfg, warnings)?;
    Ok(Walks {
        tracks,
        user_of_track,
        unanchored,
        measured,
        axes,
    })
}

/// The walks with no waypoint, their tracks from the origin (for the chains and the localisation).
fn unanchored_tracks(
    ds: &Dataset,
    users: &[usize],
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Vec<(usize, Track)> {
    let built: Vec<Result<Option<Track>>> = users
        .par_iter()
        .map(|&u| crate::stages::localize::walk_track(&ds.users[u], cfg))
        .collect();
    let mut walks = Vec::new();
    for (&u, r) in users.iter().zip(built) {
        match r {
            Ok(Some(tr)) => walks.push((u, tr)),
            Ok(None) => warnings.push(format!(
                "{}: fewer than two scans with motion: not localised",
                ds.users[u].name
            )),
            Err(e) => warnings.push(format!("{}: not localised: {e}", ds.users[u].name)),
        }
    }
    walks
}

/// The floor's walking directions (beyond the paper): learned from the step-counter tracks, which are
/// then rebuilt with their headings snapped. Returns the directions and the tracks as measured, for the
/// raw baseline; neither when `motion.building_axes` is off or the directions are too weak.
fn snap_to_axes(
    ds: &Dataset,
    tracks: &mut Vec<Track>,
    user_of_track: &[usize],
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Result<(Option<BuildingAxes>, Option<Vec<Track>>)> {
    if !cfg.motion.snaps_to_axes() {
        return Ok((None, None));
    }
    let pdr_tracks = tracks
        .iter()
        .zip(user_of_track)
        .filter(|(_, &u)| !uses_tango(&ds.users[u], &cfg.motion))
        .map(|(t, _)| t);
    let m = &cfg.motion;
    let anchored = cfg.start.protocol == StartProtocol::Anchored;
    match BuildingAxes::learn_checked(pdr_tracks, m.axis_gate, m.axis_min_strength) {
        Ok(a) => {
            let rebuilt: Result<Vec<Track>> = user_of_track
                .par_iter()
                .map(|&u| walk_track(&ds.users[u], &cfg.motion, anchored, Some(&a)))
                .collect();
            let measured = std::mem::replace(tracks, rebuilt?);
            Ok((Some(a), Some(measured)))
        }
        Err(why) => {
            warnings.stage_idle(
                DecidedKey::BuildingAxes,
                format!("motion.building_axes: {why}"),
            );
            Ok((None, None))
        }
    }
}
