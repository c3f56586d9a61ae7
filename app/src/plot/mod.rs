//! SVG plots of planar trajectories (ground truth, odometry, estimates) and of graph edges, with equal
//! axis scales, a metre grid and a legend. Output is deterministic.

use svg::node::element::{Group, Line, Polyline, Rectangle, Text};
use svg::Document;

/// The colours of the series that name walks or settings, in order (no grey and no black: those mark
/// maps, loops and ground truth).
pub const PALETTE: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// One polyline of the plot.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub color: String,
    pub points: Vec<[f64; 2]>,
    pub dashed: bool,
    pub width: f64,
}

impl Series {
    pub fn new(name: &str, color: &str, points: Vec<[f64; 2]>) -> Self {
        Series {
            name: name.into(),
            color: color.into(),
            points,
            dashed: false,
            width: 1.5,
        }
    }

    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// A set of segments drawn thin (loop closures, correspondences).
#[derive(Clone, Debug)]
pub struct Segments {
    pub name: String,
    pub color: String,
    pub segments: Vec<([f64; 2], [f64; 2])>,
    /// Stroke width, px.
    pub width: f64,
}

impl Segments {
    /// Thin segments (0.8 px).
    pub fn new(name: &str, color: &str, segments: Vec<([f64; 2], [f64; 2])>) -> Self {
        Segments {
            name: name.into(),
            color: color.into(),
            segments,
            width: 0.8,
        }
    }

    /// Drawn `width` px wide.
    pub fn width(mut self, width: f64) -> Self {
        self.width = width;
        self
    }
}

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
    pub title: String,
    pub series: Vec<Series>,
    pub segments: Vec<Segments>,
    /// Wall segments or outlines drawn grey underneath everything.
    pub background: Vec<([f64; 2], [f64; 2])>,
    /// The background's legend entry ("walls" when empty).
    pub background_name: String,
}

const WIDTH: f64 = 900.0;
/// Walls and outlines: light, so loops and walks drawn over them stand out.
const WALLS: &str = "#c7c7c7";
const MARGIN: f64 = 50.0;

impl TrajectoryPlot {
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
            + usize::from(!self.background.is_empty());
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
        let legend: Vec<(&str, &str, bool)> = self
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
        for (name, color, dashed) in legend {
            let mut swatch = Line::new()
                .set("x1", MARGIN)
                .set("x2", MARGIN + 30.0)
                .set("y1", r(y))
                .set("y2", r(y))
                .set("stroke", color)
                .set("stroke-width", 3);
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

/// A plot with independent x and y axes: lines and scatter points (for curves such as var(d|s)).
#[derive(Clone, Debug, Default)]
pub struct XyPlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Series>,
    /// `(name, colour, points)` drawn as small dots.
    pub scatter: Vec<(String, String, Vec<[f64; 2]>)>,
    /// The legend in the lower right corner instead of the upper right (for rising curves such as a
    /// distribution function).
    pub legend_low: bool,
}

impl XyPlot {
    pub fn render(&self) -> String {
        let (w, h, m) = (720.0, 480.0, 60.0);
        let pts = self
            .lines
            .iter()
            .flat_map(|s| s.points.iter())
            .chain(self.scatter.iter().flat_map(|s| s.2.iter()));
        let pts: Vec<[f64; 2]> = pts
            .copied()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect();
        let x0 = pts
            .iter()
            .map(|p| p[0])
            .fold(f64::INFINITY, f64::min)
            .min(0.0);
        let x1 = pts
            .iter()
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max)
            .max(x0 + 1e-9);
        let y0 = 0.0f64.min(pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min));
        let y1 = pts
            .iter()
            .map(|p| p[1])
            .fold(f64::NEG_INFINITY, f64::max)
            .max(y0 + 1e-9);
        let tx = |x: f64| m + (x - x0) / (x1 - x0) * (w - 2.0 * m);
        let ty = |y: f64| h - m - (y - y0) / (y1 - y0) * (h - 2.0 * m);
        let mut doc = page(w, h, &self.title, m, 15)
            .add(
                Text::new(self.x_label.clone())
                    .set("x", w / 2.0)
                    .set("y", h - 15.0)
                    .set("font-size", 12),
            )
            .add(
                Text::new(self.y_label.clone())
                    .set("x", 10)
                    .set("y", m - 12.0)
                    .set("font-size", 12),
            );
        let mut axes = Group::new().set("stroke", "#444").set("stroke-width", 1);
        axes = axes
            .add(
                Line::new()
                    .set("x1", m)
                    .set("y1", r(ty(y0)))
                    .set("x2", w - m)
                    .set("y2", r(ty(y0))),
            )
            .add(
                Line::new()
                    .set("x1", m)
                    .set("y1", r(ty(y0)))
                    .set("x2", m)
                    .set("y2", m),
            );
        let mut labels = Group::new().set("font-size", 10).set("fill", "#666");
        let (sx, sy) = (nice_step((x1 - x0) / 6.0), nice_step((y1 - y0) / 6.0));
        for v in ticks(x0, x1 + 1e-12, sx) {
            labels = labels.add(
                Text::new(format!("{}", r(v)))
                    .set("x", r(tx(v) - 8.0))
                    .set("y", r(ty(y0) + 14.0)),
            );
        }
        for v in ticks(y0, y1 + 1e-12, sy) {
            labels = labels.add(
                Text::new(format!("{}", r(v)))
                    .set("x", 15)
                    .set("y", r(ty(v) + 3.0)),
            );
        }
        doc = doc.add(axes).add(labels);
        // Legend entries right-aligned at the plot's right edge, so long names stay on the page.
        let entries = (self.scatter.len() + self.lines.len()) as f64;
        let mut legend_y = if self.legend_low {
            h - m - 12.0 - 16.0 * (entries - 1.0).max(0.0)
        } else {
            m
        };
        let legend_x = w - m;
        for (name, color, p) in &self.scatter {
            let mut g = Group::new()
                .set("fill", color.as_str())
                .set("opacity", 0.35);
            for q in p {
                g = g.add(
                    svg::node::element::Circle::new()
                        .set("cx", r(tx(q[0])))
                        .set("cy", r(ty(q[1])))
                        .set("r", 1.5),
                );
            }
            doc = doc.add(g).add(
                Text::new(name.clone())
                    .set("x", legend_x)
                    .set("y", r(legend_y))
                    .set("text-anchor", "end")
                    .set("font-size", 11)
                    .set("fill", color.as_str()),
            );
            legend_y += 16.0;
        }
        for s in &self.lines {
            let pts: Vec<String> = s
                .points
                .iter()
                .map(|p| format!("{},{}", r(tx(p[0])), r(ty(p[1]))))
                .collect();
            doc = doc
                .add(
                    Polyline::new()
                        .set("points", pts.join(" "))
                        .set("fill", "none")
                        .set("stroke", s.color.as_str())
                        .set("stroke-width", 2.5),
                )
                .add(
                    Text::new(s.name.clone())
                        .set("x", legend_x)
                        .set("y", r(legend_y))
                        .set("text-anchor", "end")
                        .set("font-size", 11)
                        .set("fill", s.color.as_str()),
                );
            legend_y += 16.0;
        }
        doc.to_string()
    }
}

/// Horizontal bars: one row per category, one bar per series in it (e.g. each dataset's error for the
/// estimate and the raw odometry), the value written at the bar's end.
#[derive(Clone, Debug, Default)]
pub struct BarPlot {
    pub title: String,
    pub x_label: String,
    pub categories: Vec<String>,
    /// `(name, colour, one value per category)`; a non-finite value draws no bar.
    pub series: Vec<(String, String, Vec<f64>)>,
}

impl BarPlot {
    pub fn render(&self) -> String {
        let (label_w, m, bar_h) = (160.0, 40.0, 12.0);
        let row_h = bar_h * self.series.len().max(1) as f64 + 10.0;
        let w = 760.0;
        let h =
            2.0 * m + 30.0 + row_h * self.categories.len() as f64 + 16.0 * self.series.len() as f64;
        let max = self
            .series
            .iter()
            .flat_map(|s| s.2.iter())
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max)
            .max(1e-9);
        let plot_w = w - label_w - 2.0 * m;
        let tx = |v: f64| label_w + m + v / max * plot_w;
        let mut doc = page(w, r(h), &self.title, m, 15);
        let top = m + 10.0;
        for (k, cat) in self.categories.iter().enumerate() {
            let y = top + k as f64 * row_h;
            doc = doc.add(
                Text::new(cat.clone())
                    .set("x", m)
                    .set("y", r(y + row_h / 2.0))
                    .set("font-size", 11),
            );
            for (j, (_, color, values)) in self.series.iter().enumerate() {
                let Some(v) = values.get(k).copied().filter(|v| v.is_finite()) else {
                    continue;
                };
                let yb = y + j as f64 * bar_h;
                doc = doc
                    .add(
                        Rectangle::new()
                            .set("x", r(label_w + m))
                            .set("y", r(yb))
                            .set("width", r(tx(v) - label_w - m))
                            .set("height", bar_h - 2.0)
                            .set("fill", color.as_str()),
                    )
                    .add(
                        Text::new(format!("{v:.2}"))
                            .set("x", r(tx(v) + 4.0))
                            .set("y", r(yb + bar_h - 3.0))
                            .set("font-size", 9)
                            .set("fill", "#444"),
                    );
            }
        }
        let axis_y = top + row_h * self.categories.len() as f64;
        doc = doc
            .add(
                Line::new()
                    .set("x1", label_w + m)
                    .set("y1", r(axis_y))
                    .set("x2", w - m)
                    .set("y2", r(axis_y))
                    .set("stroke", "#444"),
            )
            .add(
                Text::new(self.x_label.clone())
                    .set("x", label_w + m)
                    .set("y", r(axis_y + 18.0))
                    .set("font-size", 12),
            );
        for (j, (name, color, _)) in self.series.iter().enumerate() {
            doc = doc.add(
                Text::new(name.clone())
                    .set("x", label_w + m)
                    .set("y", r(axis_y + 36.0 + 16.0 * j as f64))
                    .set("font-size", 11)
                    .set("fill", color.as_str()),
            );
        }
        doc.to_string()
    }
}

/// A white page of `w` x `h` px with its title at (`x`, 25).
fn page(w: f64, h: f64, title: &str, x: f64, font_size: u32) -> Document {
    Document::new()
        .set("viewBox", (0, 0, w, h))
        .set("width", w)
        .set("height", h)
        .set("font-family", "sans-serif")
        .add(
            Rectangle::new()
                .set("width", "100%")
                .set("height", "100%")
                .set("fill", "white"),
        )
        .add(
            Text::new(title.to_string())
                .set("x", x)
                .set("y", 25)
                .set("font-size", font_size),
        )
}

/// Rounds to 0.01 px so the text stays small and stable.
fn r(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// The multiples of `step` in `[lo, hi]`, computed from integers so they neither drift nor print as
/// "-0".
fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step).ceil() as i64;
    (first..)
        .map(|k| k as f64 * step + 0.0)
        .take_while(|v| *v <= hi)
        .collect()
}

/// 1, 2 or 5 times a power of ten, at least `x`.
/// The empirical distribution function of `values` (the non-finite ones left out) as a staircase:
/// `(value, fraction of values at or below it)`, at most `max_steps` steps (quantiles evenly spaced in
/// rank, the largest value always kept, so a crowd's thousands of errors stay a small plot).
pub fn cdf(values: &[f64], max_steps: usize) -> Vec<[f64; 2]> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 || max_steps == 0 {
        return Vec::new();
    }
    let steps = n.min(max_steps);
    let mut out = vec![[v[0], 0.0]];
    let mut prev = 0.0;
    for k in 1..=steps {
        // The k-th of `steps` rank positions, the last one being the largest value.
        let i = (k * n).div_ceil(steps) - 1;
        let f = (i + 1) as f64 / n as f64;
        out.push([v[i], prev]);
        out.push([v[i], f]);
        prev = f;
    }
    out
}

/// The distribution functions of several sets of errors in one plot, `(legend, colour, errors)` each,
/// metres along x.
pub fn error_distribution(title: &str, curves: &[(String, &str, &[f64])]) -> XyPlot {
    XyPlot {
        title: title.into(),
        x_label: "position error (m)".into(),
        y_label: "fraction of samples at or below".into(),
        lines: curves
            .iter()
            .map(|(name, color, errors)| Series::new(name, color, cdf(errors, 400)))
            .collect(),
        legend_low: true,
        ..Default::default()
    }
}

fn nice_step(x: f64) -> f64 {
    let p = 10f64.powf(x.max(1e-9).log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= x)
        .unwrap_or(10.0 * p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_are_clipped_to_the_box() {
        let segs = [
            ([-5.0, 5.0], [15.0, 5.0]), // crosses the box
            ([2.0, 2.0], [3.0, 3.0]),   // inside
            ([20.0, 0.0], [30.0, 0.0]), // outside
            ([-1.0, 0.0], [-1.0, 9.0]), // parallel to an edge, outside
        ];
        let c = clip_segments(&segs, [0.0, 0.0, 10.0, 10.0]);
        assert_eq!(c, vec![([0.0, 5.0], [10.0, 5.0]), ([2.0, 2.0], [3.0, 3.0])]);
    }

    #[test]
    fn ticks_are_exact_multiples_and_never_negative_zero() {
        let t = ticks(-2.0, 61.0, 20.0);
        assert_eq!(t, vec![0.0, 20.0, 40.0, 60.0]);
        assert!(t[0].is_sign_positive());
        assert_eq!(format!("{:.0}", t[0]), "0");
        // 0.1 does not add up to 0.3 by repeated addition; multiples of it land on the printed values.
        let t = ticks(0.0, 0.3 + 1e-12, 0.1);
        assert_eq!(t.len(), 4);
        assert_eq!(format!("{}", r(t[3])), "0.3");
        assert!(ticks(0.0, f64::NAN, 1.0).is_empty());
    }

    #[test]
    fn renders_series_segments_and_legend() {
        let mut p = TrajectoryPlot::new("test");
        p.series.push(Series::new(
            "truth",
            "black",
            vec![[0.0, 0.0], [10.0, 0.0], [10.0, 5.0]],
        ));
        p.series
            .push(Series::new("odometry", "red", vec![[0.0, 0.0], [9.0, 1.0]]).dashed());
        p.segments.push(Segments::new(
            "loops",
            "green",
            vec![([0.0, 0.0], [10.0, 5.0])],
        ));
        let svg = p.render();
        assert!(svg.starts_with("<svg"));
        assert_eq!(svg.matches("<polyline").count(), 2);
        // The dashed series, and its legend entry.
        assert_eq!(svg.matches("stroke-dasharray").count(), 2);
        assert!(svg.contains("truth") && svg.contains("loops"));
        // x = 10 maps to the right margin: the plot spans 800 px for 10 m.
        assert!(svg.contains("850,50"), "{svg}");
        assert_eq!(svg, p.render(), "deterministic");
        assert_eq!(nice_step(1.3), 2.0);
        assert_eq!(nice_step(0.04), 0.05);
    }

    #[test]
    fn cdf_is_a_staircase_to_one() {
        let c = cdf(&[3.0, 1.0, f64::NAN, 2.0, 4.0], 10);
        assert_eq!(
            c,
            vec![
                [1.0, 0.0],
                [1.0, 0.0],
                [1.0, 0.25],
                [2.0, 0.25],
                [2.0, 0.5],
                [3.0, 0.5],
                [3.0, 0.75],
                [4.0, 0.75],
                [4.0, 1.0]
            ]
        );
        // Thinned to 2 steps: the median and the maximum.
        let c = cdf(&[3.0, 1.0, 2.0, 4.0], 2);
        assert_eq!(
            c,
            vec![[1.0, 0.0], [2.0, 0.0], [2.0, 0.5], [4.0, 0.5], [4.0, 1.0]]
        );
        assert!(cdf(&[f64::NAN], 5).is_empty());
    }

    #[test]
    fn bars_per_category_and_series() {
        let p = BarPlot {
            title: "errors".into(),
            x_label: "mean error (m)".into(),
            categories: vec!["F4".into(), "B1".into()],
            series: vec![
                ("estimate".into(), "#1f77b4".into(), vec![2.0, f64::NAN]),
                ("odometry".into(), "#7f7f7f".into(), vec![4.0, 3.0]),
            ],
        };
        let svg = p.render();
        // Three bars (the NaN draws none) plus the background.
        assert_eq!(svg.matches("<rect").count(), 4, "{svg}");
        assert!(
            svg.contains("4.00") && svg.contains("F4") && svg.contains("estimate"),
            "{svg}"
        );
        // The longest bar spans the plot: 760 - 160 - 2 * 40 = 520 px.
        assert!(svg.contains("width=\"520\""), "{svg}");
        assert_eq!(svg, p.render(), "deterministic");
    }
}
