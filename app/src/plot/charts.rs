//! Charts with independent axes: curves and scatter (`XyPlot`), horizontal bars (`BarPlot`), and error
//! distributions.
use super::{nice_step, page, r, ticks, Series};
use svg::node::element::{Group, Line, Polyline, Rectangle, Text};

/// A plot with independent x and y axes: lines and scatter points (for curves such as var(d|s)).
#[derive(Clone, Debug, Default)]
pub struct XyPlot {
    /// Title above the plot.
    pub title: String,
    /// The x axis's label.
    pub x_label: String,
    /// The y axis's label.
    pub y_label: String,
    /// Curves drawn as polylines.
    pub lines: Vec<Series>,
    /// `(name, colour, points)` drawn as small dots.
    pub scatter: Vec<(String, String, Vec<[f64; 2]>)>,
    /// The legend in the lower right corner instead of the upper right (for rising curves such as a
    /// distribution function).
    pub legend_low: bool,
}

impl XyPlot {
    /// The plot as an SVG document (720 x 480 px).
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
    /// Title above the plot.
    pub title: String,
    /// The value axis's label.
    pub x_label: String,
    /// The rows' names, top to bottom.
    pub categories: Vec<String>,
    /// `(name, colour, one value per category)`; a non-finite value draws no bar.
    pub series: Vec<(String, String, Vec<f64>)>,
}

impl BarPlot {
    /// The plot as an SVG document (760 px wide, as tall as its rows need).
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
