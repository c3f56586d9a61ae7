//! SVG plots of planar trajectories (ground truth, odometry, estimates) and of graph edges, with equal
//! axis scales, a metre grid and a legend. Output is deterministic.

mod charts;
mod trajectory;

pub use charts::{cdf, error_distribution, BarPlot, XyPlot};
pub use trajectory::{clip_segments, TrajectoryPlot};

use svg::node::element::{Rectangle, Text};
use svg::Document;

/// The colours of the series that name walks or settings, in order (no grey and no black: those mark
/// maps, loops and ground truth).
pub const PALETTE: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// One polyline of the plot.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry (a trajectory plot shows none when empty).
    pub name: String,
    /// Stroke colour, an SVG colour such as `#1f77b4`.
    pub color: String,
    /// The vertices, in the plot's units (m for trajectories).
    pub points: Vec<[f64; 2]>,
    /// Drawn dashed (trajectory plots).
    pub dashed: bool,
    /// Stroke width, px (trajectory plots; an `XyPlot` draws its lines 2.5 px wide).
    pub width: f64,
}

impl Series {
    /// A solid series 1.5 px wide.
    pub fn new(name: &str, color: &str, points: Vec<[f64; 2]>) -> Self {
        Series {
            name: name.into(),
            color: color.into(),
            points,
            dashed: false,
            width: 1.5,
        }
    }

    /// The series drawn dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// A set of segments drawn thin (loop closures, correspondences).
#[derive(Clone, Debug)]
pub struct Segments {
    /// Legend entry (none when empty).
    pub name: String,
    /// Stroke colour, an SVG colour such as `#1f77b4`.
    pub color: String,
    /// The segments' end points, in the plot's units.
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
