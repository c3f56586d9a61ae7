//! The picture of `rfslam localize`: the walks placed on the map, over the map's fingerprints, beside
//! their ground truth when they have some.
use super::{LocalizedWalk, RadioMap};
use crate::dataset::UserLog;
use crate::plot::{Segments, Series, TrajectoryPlot, PALETTE};

/// Half the size of the cross that marks a map fingerprint, m.
const MARK: f64 = 0.3;

/// The walks `placed` (with their logs) over `map`: each map fingerprint a small grey cross, each walk
/// as placed, its ground truth dashed in black when it has some. A crowd of walks is drawn unnamed.
pub fn placement_plot(map: &RadioMap, placed: &[(&UserLog, &LocalizedWalk)]) -> TrajectoryPlot {
    let mut p = TrajectoryPlot::new(&format!(
        "{} walk(s) localised on a radio map of {} fingerprints",
        placed.len(),
        map.len()
    ));
    let marks = (0..map.len())
        .flat_map(|j| {
            let [x, y] = map.position(j);
            [
                ([x - MARK, y], [x + MARK, y]),
                ([x, y - MARK], [x, y + MARK]),
            ]
        })
        .collect();
    p.segments
        .push(Segments::new("radio map fingerprints", "#c7c7c7", marks));
    let named = placed.len() <= 12;
    let mut truth_named = false;
    for (k, (log, w)) in placed.iter().enumerate() {
        if !log.ground_truth.is_empty() {
            let name = if named {
                format!("{}: ground truth", log.name)
            } else if !truth_named {
                "ground truth".into()
            } else {
                String::new()
            };
            truth_named = true;
            p.series.push(
                Series::new(
                    &name,
                    "#000000",
                    log.ground_truth.iter().map(|g| [g.x, g.y]).collect(),
                )
                .dashed(),
            );
        }
        let name = if named { log.name.as_str() } else { "" };
        p.series.push(Series::new(
            name,
            PALETTE[k % PALETTE.len()],
            w.placed.poses.iter().map(|q| [q.x, q.y]).collect(),
        ));
    }
    p
}
