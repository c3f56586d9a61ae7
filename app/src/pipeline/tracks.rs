//! The motion stage: one track per walk (Tango-style poses or the step counter), each moved onto its
//! anchor under anchored starts, its headings snapped to the building axes when asked for.
use crate::config::{Config, MotionSource, StartProtocol, Unanchored};
use crate::dataset::{Dataset, UserLog};
use crate::error::{Error, Result};
use crate::motion::{tango, BuildingAxes, Pdr, Track};
use rayon::prelude::*;
use rfslam_graph::variables::Pose2;

/// The walks the later stages work on.
pub(super) struct Walks {
    pub tracks: Vec<Track>,
    /// Index into the dataset's users of each track.
    pub user_of_track: Vec<usize>,
    /// Anchored starts: the walks with no waypoint (dataset user, track from the origin), which wait for
    /// the anchored walks' map.
    pub free: Vec<(usize, Track)>,
    /// With building axes: the tracks with the compass as measured, for the raw baseline.
    pub measured: Option<Vec<Track>>,
    pub axes: Option<BuildingAxes>,
}

/// The position a track's first node is anchored at: the first waypoint, carried to the node's time by
/// the track's own odometry (the walk between the two), so no other waypoint is used.
fn anchor(log: &UserLog, track: &Track) -> Option<[f64; 2]> {
    let g = log.ground_truth.first()?;
    let first = track.nodes.first()?;
    // Odometry at the waypoint's time; before or after the odometry's span, its first or last pose.
    let at = |t: f64| {
        crate::motion::interpolate_pose(&track.dense, t).or_else(|| {
            let (a, b) = (track.dense.first()?, track.dense.last()?);
            Some(if t < a.0 { a.1 } else { b.1 })
        })
    };
    let p = at(g.t).unwrap_or(first.pose);
    Some([g.x + first.pose.x - p.x, g.y + first.pose.y - p.y])
}

/// Whether a user's track comes from Tango-style poses (else from the step counter).
pub(super) fn uses_tango(log: &UserLog, cfg: &Config) -> bool {
    match cfg.motion.source {
        MotionSource::Tango => true,
        MotionSource::Step => false,
        MotionSource::Auto => !log.odometry.is_empty(),
    }
}

/// The track of one user under `cfg` (motion source, step model, start protocol), its step-counter
/// headings snapped to `axes` when given.
pub fn user_track(log: &UserLog, cfg: &Config, axes: Option<&BuildingAxes>) -> Result<Track> {
    let m = &cfg.motion;
    let use_tango = uses_tango(log, cfg);
    let anchored = cfg.start.protocol == StartProtocol::Anchored;
    if anchored && log.ground_truth.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no ground-truth waypoint to anchor the track at",
            log.source.display()
        )));
    }
    let mut track = if use_tango {
        tango::track(log, &m.tango_noise)?
    } else {
        let pdr = Pdr {
            step_length: m.step_length,
            axes: axes.copied(),
            ..Default::default()
        };
        pdr.track(log, Pose2::IDENTITY, &m.pdr_noise)?
    };
    if anchored {
        // Move the whole track so its first node sits on the anchor (headings are kept: the compass's
        // for the step counter, the odometry's own for Tango-style tracks).
        if let (Some(first), Some(a)) = (track.nodes.first().copied(), anchor(log, &track)) {
            translate(&mut track, a[0] - first.pose.x, a[1] - first.pose.y);
        }
    }
    Ok(track)
}

pub(super) fn translate(track: &mut Track, dx: f64, dy: f64) {
    for n in &mut track.nodes {
        n.pose = Pose2::new(n.pose.x + dx, n.pose.y + dy, n.pose.theta);
    }
    for d in &mut track.dense {
        d.1 = Pose2::new(d.1.x + dx, d.1.y + dy, d.1.theta);
    }
}

/// Every usable user's track. Users without scans or motion are left out with a warning; an error when
/// none is left.
pub(super) fn build(ds: &Dataset, cfg: &Config, warnings: &mut Vec<String>) -> Result<Walks> {
    let built: Vec<Result<Track>> = ds
        .users
        .par_iter()
        .map(|u| user_track(u, cfg, None))
        .collect();
    let mut tracks = Vec::new();
    let mut user_of_track = Vec::new();
    // Anchored starts: walks with no waypoint wait for the anchored walks' map.
    let mut unanchored = Vec::new();
    for (k, r) in built.into_iter().enumerate() {
        let u = &ds.users[k];
        if cfg.start.protocol == StartProtocol::Anchored
            && cfg.start.unanchored == Unanchored::Localize
            && u.ground_truth.is_empty()
        {
            unanchored.push(k);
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
    let free = unanchored_tracks(ds, &unanchored, cfg, warnings);
    if tracks.is_empty() && unanchored.len() == ds.users.len() {
        return Err(Error::Invalid(format!(
            "{}: start.protocol = \"anchored\", but none of the {} walk(s) has a ground-truth waypoint to anchor it at (walks without one are localised on the anchored walks' map, so some must have one; start.protocol = \"unknown\" places walks from WiFi alone)",
            ds.source.display(),
            unanchored.len()
        )));
    }
    if tracks.is_empty() {
        // Why the users were left out is the error's substance: the first reason, and how many more.
        let why = match warnings.as_slice() {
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
        free,
        measured,
        axes,
    })
}

/// The walks with no waypoint, their tracks from the origin (for the chains and the localisation).
fn unanchored_tracks(
    ds: &Dataset,
    users: &[usize],
    cfg: &Config,
    warnings: &mut Vec<String>,
) -> Vec<(usize, Track)> {
    let built: Vec<Result<Option<Track>>> = users
        .par_iter()
        .map(|&u| crate::localize::walk_track(&ds.users[u], cfg))
        .collect();
    let mut free = Vec::new();
    for (&u, r) in users.iter().zip(built) {
        match r {
            Ok(Some(tr)) => free.push((u, tr)),
            Ok(None) => warnings.push(format!(
                "{}: fewer than two scans with motion: not localised",
                ds.users[u].name
            )),
            Err(e) => warnings.push(format!("{}: not localised: {e}", ds.users[u].name)),
        }
    }
    free
}

/// The floor's walking directions (beyond the paper): learned from the step-counter tracks, which are
/// then rebuilt with their headings snapped. Returns the directions and the tracks as measured, for the
/// raw baseline; neither when `motion.building_axes` is off or the directions are too weak.
fn snap_to_axes(
    ds: &Dataset,
    tracks: &mut Vec<Track>,
    user_of_track: &[usize],
    cfg: &Config,
    warnings: &mut Vec<String>,
) -> Result<(Option<BuildingAxes>, Option<Vec<Track>>)> {
    if !cfg.motion.snaps_to_axes() {
        return Ok((None, None));
    }
    let pdr_tracks = tracks
        .iter()
        .zip(user_of_track)
        .filter(|(_, &u)| !uses_tango(&ds.users[u], cfg))
        .map(|(t, _)| t);
    let m = &cfg.motion;
    match BuildingAxes::learn_checked(pdr_tracks, m.axis_gate, m.axis_min_strength) {
        Ok(a) => {
            let rebuilt: Result<Vec<Track>> = user_of_track
                .par_iter()
                .map(|&u| user_track(&ds.users[u], cfg, Some(&a)))
                .collect();
            let measured = std::mem::replace(tracks, rebuilt?);
            Ok((Some(a), Some(measured)))
        }
        Err(why) => {
            warnings.push(format!("motion.building_axes: {why}"));
            Ok((None, None))
        }
    }
}
