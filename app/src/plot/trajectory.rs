//! Trajectory plots in metres: walks, segments (loops, links) and walls, with a legend.
use super::{nice_step, page, r, ticks, Segments, Series};
use svg::node::element::{Group, Line, Polyline, Rectangle, Text};

/// The parts of `segments` inside the box `[x0, y0, x1, y1]` (Liang-Barsky clipping): a floor plan cut
/// to the neighbourhood of one walk.
pub fn clip_segments(
    segments: &[([f64; 2], [f64; 2])],
    bbox: [f64; 4],
) -> Vec<([f64; 2], [f64; 2])> {
    let [x0, y0, x1, y1] = bbox;
    segments
        .iter()
        .filter_map(|&(a, b)| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for (p, q) in [
                (-dx, a[0] - x0),
                (dx, x1 - a[0]),
                (-dy, a[1] - y0),
                (dy, y1 - a[1]),
            ] {
                if p == 0.0 {
                    if q < 0.0 {
                        return None;
                    }
                } else if p < 0.0 {
                    lo = lo.max(q / p);
                } else {
                    hi = hi.min(q / p);
                }
            }
            (lo <= hi).then(|| {
                (
                    [a[0] + lo * dx, a[1] + lo * dy],
                    [a[0] + hi * dx, a[1] + hi * dy],
                )
            })
        })
        .collect()
}

/// A trajectory plot in metres.
#[derive(Clone, Debug, Default)]
pub struct TrajectoryPlot {
    /// Title above the plot.
    pub title: String,
    /// Polylines: walks, estimates, ground truth.
    pub series: Vec<Series>,
    /// Thin segments: loops, links, correspondences.
    pub segments: Vec<Segments>,
    /// Wall segments or outlines drawn grey underneath everything.
    pub background: Vec<([f64; 2], [f64; 2])>,
    /// The background's legend entry ("walls" when empty).
    pub background_name: String,
    /// A floor plan's walkable area as rectangles `[x0, y0, x1, y1]`, shaded under everything.
    pub area: Vec<[f64; 4]>,
}

const WIDTH: f64 = 900.0;
/// Walls and outlines: light, so loops and walks drawn over them stand out.
const WALLS: &str = "#c7c7c7";
const MARGIN: f64 = 50.0;
/// A floor plan's walkable area: a pale green, under the walls.
const AREA: &str = "#e3f2e1";

impl TrajectoryPlot {
    /// An empty plot titled `title`.
    pub fn new(title: &str) -> Self {
        TrajectoryPlot {
            title: title.into(),
            ..Default::default()
        }
    }

    /// The box around everything drawn, `[x0, y0, x1, y1]`.
    pub fn bounds(&self) -> Option<[f64; 4]> {
        let pts = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .chain(
                self.segments
                    .iter()
                    .flat_map(|s| s.segments.iter().flat_map(|(a, b)| [*a, *b])),
            )
            .chain(self.background.iter().flat_map(|(a, b)| [*a, *b]))
            .filter(|p| p[0].is_finite() && p[1].is_finite());
        let mut b: Option<[f64; 4]> = None;
        for p in pts {
            let v = b.get_or_insert([p[0], p[1], p[0], p[1]]);
            v[0] = v[0].min(p[0]);
            v[1] = v[1].min(p[1]);
            v[2] = v[2].max(p[0]);
            v[3] = v[3].max(p[1]);
        }
        b
    }

    /// Renders the SVG document as text.
    pub fn render(&self) -> String {
        let [x0, y0, x1, y1] = self.bounds().unwrap_or([0.0, 0.0, 1.0, 1.0]);
        let span = (x1 - x0).max(y1 - y0).max(1e-9);
        let scale = (WIDTH - 2.0 * MARGIN) / span;
        // Unnamed series (a crowd's walks) have no legend entry.
        let entries = self.series.iter().filter(|s| !s.name.is_empty()).count()
            + self.segments.len()
            + usize::from(!self.background.is_empty())
            + usize::from(!self.area.is_empty());
        let height = (y1 - y0) * scale + 2.0 * MARGIN + 20.0 * entries as f64 + 50.0;
        // y grows upwards in the plot.
        let tx = |x: f64| MARGIN + (x - x0) * scale;
        let ty = |y: f64| MARGIN + (y1 - y) * scale;
        let mut doc = page(WIDTH, height.round(), &self.title, MARGIN, 16);
        // A metre grid at a round spacing.
        let step = nice_step(span / 8.0);
        let mut grid = Group::new().set("stroke", "#e4e4e4").set("stroke-width", 1);
        let mut labels = Group::new().set("font-size", 10).set("fill", "#888");
        for gx in ticks(x0, x1, step) {
            grid = grid.add(
                Line::new()
                    .set("x1", r(tx(gx)))
                    .set("x2", r(tx(gx)))
                    .set("y1", r(ty(y0)))
                    .set("y2", r(ty(y1))),
            );
            labels = labels.add(
                Text::new(format!("{gx:.0}"))
                    .set("x", r(tx(gx)))
                    .set("y", r(ty(y0) + 14.0)),
            );
        }
        for gy in ticks(y0, y1, step) {
            grid = grid.add(
                Line::new()
                    .set("x1", r(tx(x0)))
                    .set("x2", r(tx(x1)))
                    .set("y1", r(ty(gy)))
                    .set("y2", r(ty(gy))),
            );
            labels = labels.add(
                Text::new(format!("{gy:.0}"))
                    .set("x", r(tx(x0) - 30.0))
                    .set("y", r(ty(gy))),
            );
        }
        let axis_y = ty((y0 + y1) / 2.0);
        labels = labels
            .add(
                Text::new("x (m)")
                    .set("x", r(tx((x0 + x1) / 2.0)))
                    .set("y", r(ty(y0) + 30.0))
                    .set("font-size", 12)
                    .set("fill", "#444"),
            )
            .add(
                Text::new("y (m)")
                    .set("x", 0)
                    .set("y", 0)
                    .set("font-size", 12)
                    .set("fill", "#444")
                    .set("text-anchor", "middle")
                    .set(
                        "transform",
                        format!("translate(12,{}) rotate(-90)", r(axis_y)),
                    ),
            );
        doc = doc.add(grid).add(labels);
        // Segments in plot coordinates, added to a styled group.
        let lines = |mut g: Group, segs: &[([f64; 2], [f64; 2])]| {
            for (a, b) in segs {
                g = g.add(
                    Line::new()
                        .set("x1", r(tx(a[0])))
                        .set("y1", r(ty(a[1])))
                        .set("x2", r(tx(b[0])))
                        .set("y2", r(ty(b[1]))),
                );
            }
            g
        };
        if !self.area.is_empty() {
            let mut g = Group::new().set("fill", AREA).set("stroke", "none");
            for a in &self.area {
                g = g.add(
                    Rectangle::new()
                        .set("x", r(tx(a[0])))
                        .set("y", r(ty(a[3])))
                        .set("width", r((a[2] - a[0]) * scale))
                        .set("height", r((a[3] - a[1]) * scale)),
                );
            }
            doc = doc.add(g);
        }
        if !self.background.is_empty() {
            doc = doc.add(lines(
                Group::new().set("stroke", WALLS).set("stroke-width", 1.5),
                &self.background,
            ));
        }
        for s in &self.segments {
            let g = Group::new()
                .set("stroke", s.color.as_str())
                .set("stroke-width", s.width)
                .set("stroke-linecap", "round")
                .set("opacity", 0.85);
            doc = doc.add(lines(g, &s.segments));
        }
        for s in &self.series {
            let pts: Vec<String> = s
                .points
                .iter()
                .filter(|p| p[0].is_finite() && p[1].is_finite())
                .map(|p| format!("{},{}", r(tx(p[0])), r(ty(p[1]))))
                .collect();
            let mut line = Polyline::new()
                .set("points", pts.join(" "))
                .set("fill", "none")
                .set("stroke", s.color.as_str())
                .set("stroke-width", s.width)
                .set("stroke-linejoin", "round");
            if s.dashed {
                line = line.set("stroke-dasharray", "6,4");
            }
            doc = doc.add(line);
        }
        // Legend below the plot.
        let mut y = ty(y0) + 55.0;
        // Each entry's line is drawn as its series is (dashed or not).
        let mut legend: Vec<(&str, &str, bool)> = self
            .series
            .iter()
            .map(|s| (s.name.as_str(), s.color.as_str(), s.dashed))
            .chain(
                self.segments
                    .iter()
                    .map(|s| (s.name.as_str(), s.color.as_str(), false)),
            )
            .filter(|(name, _, _)| !name.is_empty())
            .chain((!self.background.is_empty()).then(|| {
                let name = if self.background_name.is_empty() {
                    "walls"
                } else {
                    self.background_name.as_str()
                };
                (name, WALLS, false)
            }))
            .collect();
        if !self.area.is_empty() {
            legend.push(("walkable area (floor plan)", AREA, false));
        }
        for (name, color, dashed) in legend {
            // The area's swatch is a band of its fill, the others a line.
            let width = if color == AREA { 10 } else { 3 };
            let mut swatch = Line::new()
                .set("x1", MARGIN)
                .set("x2", MARGIN + 30.0)
                .set("y1", r(y))
                .set("y2", r(y))
                .set("stroke", color)
                .set("stroke-width", width);
            if dashed {
                swatch = swatch.set("stroke-dasharray", "6,4");
            }
            doc = doc.add(swatch).add(
                Text::new(name.to_string())
                    .set("x", MARGIN + 40.0)
                    .set("y", r(y + 4.0))
                    .set("font-size", 12),
            );
            y += 20.0;
        }
        doc = doc.add(
            Text::new(format!("grid: {step} m"))
                .set("x", WIDTH - MARGIN - 80.0)
                .set("y", 25)
                .set("font-size", 11)
                .set("fill", "#888"),
        );
        doc.to_string()
    }
}
