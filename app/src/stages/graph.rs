//! The pose graph (the paper's "Pose Graph Optimization" input): one SE(2) graph of the tracks'
//! odometry, the loops, and by start protocol the track links (common start), the anchors and chain
//! links (anchored) or the placement's links (unknown); and which tracks it barely turns against the
//! others.
use crate::config::{Config, EdgeGroup, LinkXyVariance, StartProtocol};
use crate::dataset::limits::shown;
use crate::dataset::UserLog;
use crate::error::{Error, Result};
use crate::stages::chain::ChainLink;
use crate::stages::fingerprints::Fingerprint;
use crate::stages::loops::{LoopEdge, LoopKind};
use crate::stages::model::VarianceModel;
use crate::stages::motion::{uses_tango, Track};
use rfslam_graph::graph::PoseGraph;
use rfslam_graph::noise::Information;
use rfslam_graph::variables::{wrap_angle, Pose2};

/// The graph and where each track lies in it.
pub struct BuiltGraph {
    /// The pose graph: one vertex per node, track after track.
    pub graph: PoseGraph,
    /// First vertex of each track (its nodes are consecutive vertices).
    pub first_vertex: Vec<usize>,
    /// Track links `(from track, to track, xy variance)`.
    pub links: Vec<(usize, usize, f64)>,
    /// Under the common start, the tracks whose link also holds their heading relative to track
    /// 0's, each with that variance (rad^2) and its key (`start.link_heading_variance` or `_vio`).
    pub heading_ties: Vec<(usize, f64, &'static str)>,
    /// Under the common start, how each track's loops and link hold its heading ([`heading_holds`]);
    /// empty otherwise.
    pub heading_holds: Vec<Option<HeadingHold>>,
    /// Each track's odometry edges (edge indices).
    pub odometry_edges: Vec<std::ops::Range<usize>>,
}

/// What joins the tracks besides their odometry: the loops, the placement's pairs of walks (unknown
/// starts) and the chain links (anchored starts).
pub struct WalkJoins<'a> {
    /// The loop edges.
    pub loops: &'a [LoopEdge],
    /// Pairs of walks `(a, b)` the placement joined, each an edge between their first nodes (unknown
    /// starts; empty otherwise).
    pub placed_pairs: &'a [(usize, usize)],
    /// The chain links (anchored starts; empty otherwise).
    pub chain: &'a [ChainLink],
    /// Seeded starts: the tracks anchored where an earlier round placed them, each with its anchor's
    /// position variance (m^2), as loose as that placement.
    pub placed_anchors: &'a [(usize, f64)],
}

/// Loop-edge information: the position variance given, the heading nearly unknown.
fn loop_information(xy_variance: f64, orientation_variance: f64) -> Result<Information> {
    shaped_information(xy_variance, [1.0, 1.0], orientation_variance)
}

/// A loop's information: its variance times `shape` along and across the first node's heading (the
/// frame its error is in).
fn shaped_information(xy_variance: f64, shape: [f64; 2], orientation: f64) -> Result<Information> {
    Information::from_variances([xy_variance * shape[0], xy_variance * shape[1], orientation])
        .map_err(|e| {
            let (xy, th) = (shown(xy_variance), shown(orientation));
            Error::Invalid(format!("loop edge variances {xy} m^2, {th} rad^2: {e}"))
        })
}

/// Vertices are the nodes, track after track; edges the odometry, the loops and the track links (the
/// first node of every track joined to the first node of track 0, the paper's common start; under
/// anchored starts the anchors and the chain links; under unknown ones the placement's links). Also
/// with each track's first vertex, the links and each track's odometry edges.
pub fn build_graph(
    tracks: &[Track],
    logs: &[&UserLog],
    fingerprints: &[Vec<Fingerprint>],
    joins: WalkJoins,
    model: &VarianceModel,
    cfg: &Config,
) -> Result<BuiltGraph> {
    let WalkJoins {
        loops,
        placed_pairs,
        chain,
        placed_anchors,
    } = joins;
    let mut g = PoseGraph::new();
    let mut first = Vec::with_capacity(tracks.len());
    for tr in tracks {
        first.push(g.vertices().len());
        for n in &tr.nodes {
            let id = g.vertices().len() as u64;
            g.add_vertex(id, n.pose)
                .map_err(|e| Error::Invalid(format!("{}: {e}", tr.user)))?;
        }
    }
    let vid = |track: usize, node: usize| (first[track] + node) as u64;
    let mut odometry = Vec::with_capacity(tracks.len());
    for (t, tr) in tracks.iter().enumerate() {
        let begin = g.edges().len();
        for e in &tr.edges {
            EdgeGroup::Odometry
                .add(
                    &mut g,
                    Some(vid(t, e.from)),
                    vid(t, e.from + 1),
                    e.measurement,
                    e.information,
                )
                .map_err(|err| Error::Invalid(format!("{}: {err}", tr.user)))?;
        }
        odometry.push(begin..g.edges().len());
    }
    let orient = cfg.loops.orientation_variance;
    for l in loops {
        let group = match l.kind {
            LoopKind::Fingerprint => EdgeGroup::FingerprintLoop,
            LoopKind::Turning => EdgeGroup::TurningLoop,
        };
        group
            .add(
                &mut g,
                Some(vid(l.a.track, l.a.node)),
                vid(l.b.track, l.b.node),
                Pose2::IDENTITY,
                shaped_information(l.graph_variance(), l.shape, orient)?,
            )
            .map_err(|e| Error::Invalid(format!("loop edge: {e}")))?;
    }
    let mut links = Vec::new();
    let mut heading_ties = Vec::new();
    let mut holds = Vec::new();
    if cfg.start.protocol == StartProtocol::Anchored {
        let s = &cfg.start;
        let prior = |xy: f64| {
            Information::from_variances([xy, xy, s.anchor_heading_variance])
                .map_err(|e| Error::Invalid(format!("anchor prior: {e}")))
        };
        // `user_track` moved each track onto its anchor: the prior holds its first node there.
        for (t, tr) in tracks.iter().enumerate() {
            if !logs[t].ground_truth.is_empty() {
                let placed = placed_anchors.iter().find(|(p, _)| *p == t);
                let info = prior(placed.map_or(s.anchor_xy_variance, |p| p.1))?;
                EdgeGroup::Prior
                    .add(&mut g, None, vid(t, 0), tr.nodes[0].pose, info)
                    .map_err(|e| Error::Invalid(format!("anchor prior: {e}")))?;
            }
        }
        // One walk's end at the next walk's start: a position, the heading free like a loop's.
        for c in chain {
            let last = tracks[c.from].nodes.len() - 1;
            EdgeGroup::ChainLink
                .add(
                    &mut g,
                    Some(vid(c.from, last)),
                    vid(c.to, 0),
                    Pose2::IDENTITY,
                    loop_information(c.sigma * c.sigma, orient)?,
                )
                .map_err(|e| Error::Invalid(format!("chain link: {e}")))?;
        }
    } else if cfg.start.protocol == StartProtocol::Unknown {
        // The compass on each walk's first node (its position left free: a 100 m deviation), and the
        // placement's pair offsets as edges between first nodes.
        let compass = Information::from_variances([1e4, 1e4, cfg.start.anchor_heading_variance])
            .map_err(|e| Error::Invalid(format!("compass prior: {e}")))?;
        for (t, tr) in tracks.iter().enumerate() {
            EdgeGroup::Prior
                .add(&mut g, None, vid(t, 0), tr.nodes[0].pose, compass)
                .map_err(|e| Error::Invalid(format!("compass prior: {e}")))?;
        }
        let var = cfg.placement.link_xy_variance;
        for &(a, b) in placed_pairs {
            EdgeGroup::TrackLink
                .add(
                    &mut g,
                    Some(vid(a, 0)),
                    vid(b, 0),
                    tracks[a].nodes[0].pose.between(&tracks[b].nodes[0].pose),
                    loop_information(var, orient)?,
                )
                .map_err(|e| Error::Invalid(format!("placement link: {e}")))?;
            links.push((a, b, var));
        }
    } else if cfg.loops.link_tracks {
        let var = |t: usize| match cfg.start.link_xy_variance {
            LinkXyVariance::Fixed(v) => v,
            // The variance the model gives the two first fingerprints' similarity.
            LinkXyVariance::Model => {
                model.variance(fingerprints[0][0].similarity(&fingerprints[t][0]))
            }
        };
        links = (1..tracks.len()).map(|t| (0, t, var(t))).collect();
        let vio = |t: usize| uses_tango(logs[t], &cfg.motion) && !cfg.frames.enabled;
        holds = heading_holds(tracks, loops, &links);
        let weak = |t: usize| holds[t].as_ref().is_some_and(HeadingHold::is_weak);
        for &(_, t, var) in &links {
            // The users start together facing one way. Two VIO tracks in one frame know their
            // relative heading to degrees, always tighter than loops; compasses know it to about 16
            // degrees, which holds only a track whose loops all lie in one place (held always, it
            // costs the step counter's demo 0.09 m).
            let one_frame = vio(0) && vio(t);
            let (measurement, heading_variance) = if one_frame || weak(t) || weak(0) {
                let dth = wrap_angle(tracks[t].nodes[0].pose.theta - tracks[0].nodes[0].pose.theta);
                let (v, key) = cfg.start.link_heading_variance(one_frame);
                heading_ties.push((t, v, key));
                (Pose2::new(0.0, 0.0, dth), v)
            } else {
                (Pose2::IDENTITY, orient)
            };
            EdgeGroup::TrackLink
                .add(
                    &mut g,
                    Some(vid(0, 0)),
                    vid(t, 0),
                    measurement,
                    loop_information(var, heading_variance)?,
                )
                .map_err(|e| Error::Invalid(format!("track link: {e}")))?;
        }
    }
    if cfg.start.protocol == StartProtocol::Common && holds.is_empty() {
        holds = heading_holds(tracks, loops, &links);
    }
    Ok(BuiltGraph {
        graph: g,
        first_vertex: first,
        links,
        heading_ties,
        heading_holds: holds,
        odometry_edges: odometry,
    })
}

/// Above this standard deviation (rad, ~17 degrees) a track's heading relative to the others is called
/// unobserved.
const MAX_RELATIVE_HEADING_SIGMA: f64 = 0.3;

/// How the graph's position constraints to other tracks hold a track's heading against theirs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingHold {
    /// The standard deviation of its rotation relative to the others, rad (infinite: no spread).
    pub sigma: f64,
    /// How far its constraints lie from their weighted centre, at most, m.
    pub spread: f64,
    /// How many constraints to other tracks it has.
    pub constraints: usize,
}

impl HeadingHold {
    /// Barely observed: above `MAX_RELATIVE_HEADING_SIGMA`.
    pub fn is_weak(&self) -> bool {
        self.sigma > MAX_RELATIVE_HEADING_SIGMA
    }
}

/// Per track, how its loops to other tracks and its links hold its heading against the others
/// through their positions; `None` for a track with no such constraint. Loops fix positions only (their
/// heading variance is the paper's 1000), and a link's heading tie is left out here: this is what
/// decides whether the tie is needed. A track is turned against the others through the spread of its
/// constraints to them: as a rigid body held at points `p_k` with variances `v_k`, its rotation's
/// information is `sum |p_k - p_mean|^2 / v_k` (weighted mean). When all of them sit in one place, such
/// as a common start and nothing else, the zero-transform loops there can turn the whole track at no
/// cost elsewhere. Loops count as round here (their shape, `loops.along_scale`, keeps the area of
/// their ellipse within a few percent at its calibration).
pub fn heading_holds(
    tracks: &[Track],
    loops: &[LoopEdge],
    links: &[(usize, usize, f64)],
) -> Vec<Option<HeadingHold>> {
    let mut held: Vec<Vec<([f64; 2], f64)>> = vec![Vec::new(); tracks.len()];
    let mut hold = |t: usize, node: usize, var: f64| {
        let p = tracks[t].nodes[node].pose;
        held[t].push(([p.x, p.y], var));
    };
    for l in loops.iter().filter(|l| l.a.track != l.b.track) {
        hold(l.a.track, l.a.node, l.graph_variance());
        hold(l.b.track, l.b.node, l.graph_variance());
    }
    for &(a, b, var) in links {
        hold(a, 0, var);
        hold(b, 0, var);
    }
    held.iter()
        .map(|pts| {
            if pts.is_empty() {
                return None;
            }
            let w: f64 = pts.iter().map(|(_, v)| 1.0 / v).sum();
            let c = pts.iter().fold([0.0, 0.0], |c, (p, v)| {
                [c[0] + p[0] / (v * w), c[1] + p[1] / (v * w)]
            });
            let info: f64 = pts
                .iter()
                .map(|(p, v)| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)) / v)
                .sum();
            let spread = pts
                .iter()
                .map(|(p, _)| (p[0] - c[0]).hypot(p[1] - c[1]))
                .fold(0.0, f64::max);
            Some(HeadingHold {
                sigma: info.sqrt().recip(),
                spread,
                constraints: pts.len(),
            })
        })
        .collect()
}

/// Tracks whose rotation relative to the other tracks the loops barely constrain (`holds`, from
/// [`heading_holds`]), as warnings; `tied` holds the tracks whose link holds their relative heading,
/// each with its variance, and the warning says so (track 0 is held by its tightest link).
pub fn weakly_oriented_tracks(
    tracks: &[Track],
    holds: &[Option<HeadingHold>],
    tied: &[(usize, f64, &str)],
) -> Vec<String> {
    let tie = |t: usize| {
        (tied.iter())
            .filter(|&&(u, _, _)| u == t || t == 0)
            .map(|&(_, v, key)| (v, key))
            .reduce(|a, b| if b.0 < a.0 { b } else { a })
    };
    holds
        .iter()
        .enumerate()
        .filter_map(|(t, h)| Some((t, (*h)?)))
        .filter(|(_, h)| h.is_weak())
        .map(|(t, h)| {
            let seen = format!(
                "{}: its heading relative to the other users is barely observed by the loops (+-{:.0} \
                 deg): its {} constraints to other users all lie within {:.1} m of one place",
                tracks[t].user,
                h.sigma.to_degrees().min(180.0),
                h.constraints,
                h.spread
            );
            match tie(t) {
                Some((v, key)) => format!(
                    "{seen}, so its track link holds it at the relative heading its odometry starts \
                     with (+-{:.0} deg, start.{key})",
                    v.sqrt().to_degrees()
                ),
                None => format!(
                    "{seen}, so the solve may turn the whole track; evaluate it with care or give it \
                     loops elsewhere"
                ),
            }
        })
        .collect()
}
