//! Step-counter pedestrian dead reckoning (the paper's equation): each step moves the user by the step
//! length along the compass heading at that step. Graph nodes are the poses at the WiFi scan times.
use super::{Node, StepCounter, Track};
use crate::config::{MotionNoise, StepLength};
use crate::dataset::UserLog;
use crate::error::{Error, Result};
use rfslam_graph::variables::Pose2;
use serde::{Deserialize, Serialize};

impl StepLength {
    /// The length of a step whose acceleration magnitude spans `range` (m/s^2), m.
    pub fn length(&self, range: f64) -> f64 {
        match *self {
            StepLength::Fixed { metres } => metres,
            StepLength::Weinberg { k, min, max } => (k * range.max(0.0).powf(0.25)).clamp(min, max),
        }
    }
}

/// The PDR stage's settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pdr {
    /// How steps are found in the accelerometer magnitude.
    pub counter: StepCounter,
    /// How long each step is.
    pub step_length: StepLength,
    /// The floor's walking directions: compass headings near one are snapped to it (`super::axes`).
    #[serde(skip)]
    pub axes: Option<super::BuildingAxes>,
}

impl Pdr {
    /// Dead-reckons a user from `start` (position, and the heading used only if the log has none at the
    /// first step) and places one node per scan. Errors when the log has no accelerometer or no heading.
    pub fn track(&self, log: &UserLog, start: Pose2, noise: &MotionNoise) -> Result<Track> {
        let src = log.source.display();
        if log.accelerometer.is_empty() {
            return Err(Error::Invalid(format!(
                "{src}: no accelerometer samples: cannot count steps"
            )));
        }
        if log.heading.is_empty() {
            return Err(Error::Invalid(format!(
                "{src}: no compass heading: cannot dead-reckon steps"
            )));
        }
        let detection = self.counter.detect(&log.accelerometer);
        let mut track = Track {
            user: log.name.clone(),
            ..Default::default()
        };
        // Dense track: the pose after every step, starting where the log starts.
        let t_start = log.accelerometer[0]
            .t
            .min(log.scans.first().map_or(f64::INFINITY, |s| s.t));
        let h0 = self.heading(log, t_start).unwrap_or(start.theta);
        let mut p = Pose2::new(start.x, start.y, h0);
        let mut dist = 0.0;
        let mut distances = vec![0.0];
        track.dense.push((t_start, p));
        for s in &detection.steps {
            let h = self.heading(log, s.t).unwrap_or(p.theta);
            let l = self.step_length.length(s.range);
            // After a pause, hold the position until the step that ends it begins.
            let (last_t, last_p) = *track.dense.last().expect("starts with the start pose");
            if s.t - last_t > PAUSE {
                track.dense.push((s.t - STEP_TIME, last_p));
                distances.push(dist);
            }
            p = Pose2::new(p.x + l * h.cos(), p.y + l * h.sin(), h);
            dist += l;
            track.dense.push((s.t, p));
            distances.push(dist);
        }
        // Nodes: the dense track interpolated at the scan time, heading from the compass then.
        for (k, scan) in log.scans.iter().enumerate() {
            let (pos, d) = position_at(&track.dense, &distances, scan.t);
            let h = self.heading(log, scan.t).unwrap_or(pos.theta);
            track.nodes.push(Node {
                t: scan.t,
                scan: k,
                pose: Pose2::new(pos.x, pos.y, h),
                distance: d,
            });
        }
        if detection.steps.is_empty() {
            track
                .warnings
                .push(format!("{src}: no steps detected: the user never walks"));
        }
        // A stream on another clock (or cut short) leaves the scans without steps or headings.
        let scans = span(&log.scans, |s| s.t);
        for (what, stream, fate) in [
            (
                "accelerometer",
                span(&log.accelerometer, |a| a.t),
                "no steps are counted outside it",
            ),
            (
                "compass heading",
                span(&log.heading, |h| h.t),
                "the heading is held at its nearest end outside it",
            ),
        ] {
            if let Some(share) = scans.zip(stream).and_then(|(s, a)| covered(a, s)) {
                if share < MIN_COVER {
                    track.warnings.push(format!(
                        "{src}: the {what} covers {:.0} % of the WiFi scans' time span: {fate} (is it on another clock?)",
                        100.0 * share
                    ));
                }
            }
        }
        track
            .connect(noise)
            .map_err(|e| Error::Invalid(format!("{src}: {e}")))?;
        Ok(track)
    }

    /// The compass heading at `t`, snapped to the floor's walking directions when they are known.
    fn heading(&self, log: &UserLog, t: f64) -> Option<f64> {
        let h = log.heading_at(t)?;
        Some(self.axes.map_or(h, |a| a.snap(h)))
    }
}

/// Below this share of the scans' time span covered, a motion stream gets a warning.
const MIN_COVER: f64 = 0.5;

/// The first and last time of a time-ordered stream; `None` when it is empty.
fn span<T>(v: &[T], t: impl Fn(&T) -> f64) -> Option<(f64, f64)> {
    Some((t(v.first()?), t(v.last()?)))
}

/// The share of `span` that `stream` covers; `None` for an instant (a walk of one scan).
fn covered(stream: (f64, f64), span: (f64, f64)) -> Option<f64> {
    let length = span.1 - span.0;
    (length > 0.0).then(|| ((stream.1.min(span.1) - stream.0.max(span.0)).max(0.0)) / length)
}

/// Steps further apart than this (seconds) have a pause between them.
const PAUSE: f64 = 1.5;
/// How long the step that ends a pause takes, seconds.
const STEP_TIME: f64 = 0.5;

/// Where the dense step track is at `t`, and the distance walked by then (linear between dense poses,
/// held before the first and after the last).
fn position_at(dense: &[(f64, Pose2)], dist: &[f64], t: f64) -> (Pose2, f64) {
    let k = dense.partition_point(|s| s.0 <= t);
    if k == 0 {
        return (dense[0].1, 0.0);
    }
    if k >= dense.len() {
        return (dense[dense.len() - 1].1, dist[dist.len() - 1]);
    }
    let (a, b) = (dense[k - 1], dense[k]);
    let span = b.0 - a.0;
    let f = if span > 0.0 { (t - a.0) / span } else { 1.0 };
    (
        Pose2::new(
            a.1.x + f * (b.1.x - a.1.x),
            a.1.y + f * (b.1.y - a.1.y),
            a.1.theta,
        ),
        dist[k - 1] + f * (dist[k] - dist[k - 1]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{HeadingSample, Scan};
    use crate::stages::motion::step_counter::tests::synthetic;

    #[test]
    fn walks_an_l_shape() {
        // 20 s east at 2 steps/s, then 20 s north.
        let (acc, truth) = synthetic(
            &[(2.0, 0.0), (20.0, 2.0), (20.0, 2.0), (2.0, 0.0)],
            50.0,
            0.2,
            5,
        );
        let heading: Vec<HeadingSample> = (0..440)
            .map(|k| k as f64 * 0.1)
            .map(|t| HeadingSample {
                t,
                heading: if t < 22.0 {
                    0.0
                } else {
                    std::f64::consts::FRAC_PI_2
                },
            })
            .collect();
        let scans: Vec<Scan> = (0..44)
            .map(|k| Scan {
                t: k as f64 + 0.5,
                readings: vec![],
            })
            .collect();
        let log = UserLog {
            name: "u".into(),
            accelerometer: acc,
            heading,
            scans,
            ..Default::default()
        };
        let track = Pdr::default()
            .track(&log, Pose2::IDENTITY, &MotionNoise::PDR)
            .unwrap();
        assert!(
            (track.length() - 0.7 * truth as f64).abs() < 1e-9,
            "{} steps",
            track.length() / 0.7
        );
        let end = track.nodes.last().unwrap().pose;
        assert!(
            (end.x - 28.0).abs() < 0.71 && (end.y - 28.0).abs() < 0.71,
            "{end:?}"
        );
        assert!((track.length() - 0.7 * truth as f64).abs() < 1e-9);
        assert_eq!(track.edges.len(), 43);
        let e = StepLength::Weinberg {
            k: 0.45,
            min: 0.3,
            max: 1.2,
        };
        assert!((e.length(16.0) - 0.9).abs() < 1e-12);
        assert_eq!(e.length(1e6), 1.2);
        assert!(track.warnings.is_empty(), "{:?}", track.warnings);
        // The same walk with its compass on another clock, and its accelerometer cut short.
        let late = UserLog {
            heading: (log.heading.iter())
                .map(|h| HeadingSample {
                    t: h.t + 5000.0,
                    ..*h
                })
                .collect(),
            accelerometer: log.accelerometer[..log.accelerometer.len() / 4].to_vec(),
            ..log.clone()
        };
        let w = Pdr::default()
            .track(&late, Pose2::IDENTITY, &MotionNoise::PDR)
            .unwrap()
            .warnings;
        assert!(
            w.iter()
                .any(|m| m.contains("the compass heading covers 0 %")),
            "{w:?}"
        );
        assert!(
            w.iter()
                .any(|m| m.contains("the accelerometer covers 24 %")),
            "{w:?}"
        );
    }

    #[test]
    fn needs_accelerometer_and_heading() {
        let log = UserLog {
            name: "u".into(),
            source: "walk.txt".into(),
            ..Default::default()
        };
        let e = Pdr::default()
            .track(&log, Pose2::IDENTITY, &MotionNoise::PDR)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("walk.txt") && e.contains("no accelerometer"),
            "{e}"
        );
    }
}
