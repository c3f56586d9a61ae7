//! The walkable area of a floor, as a raster: the floor outline minus the rooms that are not walkable.
//! A cell is inside when its centre is (even-odd over the outline's rings, and over each room's rings).
//! `near` is the inside dilated by the tolerance: a walk hugging a wall, or a plan drawn half a metre
//! off, still counts as in a corridor.
pub use crate::dataset::plan_areas::{PlanAreas, Polygon};

/// The most cells a raster takes (about 100 MB with its tables): a plan larger than that at the cell
/// asked for gets larger cells.
const MAX_CELLS: usize = 16_000_000;

/// The most cells a distance field is written for: a 500 m square floor at 0.25 m.
pub const MAX_FIELD_CELLS: usize = 4_000_000;

/// The walkable area on a grid of square cells.
#[derive(Clone, Debug)]
pub struct WalkableArea {
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    inside: Vec<bool>,
    near: Vec<bool>,
    /// Per cell, the nearest inside cell (by a brushfire from the inside cells), within `snap_cells`.
    nearest: Vec<u32>,
    outline_cells: usize,
}

impl WalkableArea {
    /// The area of `plan` on cells of `cell` metres (larger where the plan would need more than
    /// `MAX_CELLS`), `near` within `tolerance` metres of it.
    pub fn new(plan: &PlanAreas, cell: f64, tolerance: f64) -> WalkableArea {
        let pts = plan.outline.rings.iter().flatten();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in pts {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if !(lo[0] < hi[0] && lo[1] < hi[1]) {
            (lo, hi) = ([0.0; 2], [cell; 2]);
        }
        let span =
            (hi[0] - lo[0] + 2.0 * (tolerance + cell)) * (hi[1] - lo[1] + 2.0 * (tolerance + cell));
        let cell = cell.max((span / MAX_CELLS as f64).sqrt());
        let margin = tolerance + cell;
        let origin = [lo[0] - margin, lo[1] - margin];
        let nx = ((hi[0] - lo[0] + 2.0 * margin) / cell).ceil() as usize;
        let ny = ((hi[1] - lo[1] + 2.0 * margin) / cell).ceil() as usize;
        let mut area = WalkableArea {
            origin,
            cell,
            nx,
            ny,
            inside: vec![false; nx * ny],
            near: Vec::new(),
            nearest: Vec::new(),
            outline_cells: 0,
        };
        let outline = area.fill(&plan.outline.rings);
        area.outline_cells = outline.iter().filter(|c| **c).count();
        area.inside = outline;
        for room in plan.rooms.iter().filter(|r| !r.walkable) {
            for (i, c) in area.fill(&room.rings).into_iter().enumerate() {
                area.inside[i] &= !c;
            }
        }
        area.near = area.dilate(tolerance);
        area.nearest = area.brushfire();
        area
    }

    /// Each cell's nearest inside cell (`u32::MAX` for none): inside cells seed a breadth-first
    /// sweep (8 neighbours) that hands each cell the seed nearest in Euclidean distance among its
    /// neighbours' seeds, the usual approximation of a distance transform.
    fn brushfire(&self) -> Vec<u32> {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let mut nearest = vec![u32::MAX; self.nx * self.ny];
        let mut queue = std::collections::VecDeque::new();
        for (k, _) in self.inside.iter().enumerate().filter(|(_, c)| **c) {
            nearest[k] = k as u32;
            queue.push_back(k);
        }
        let d2 = |a: usize, b: usize| {
            let (ax, ay) = ((a % self.nx) as i64, (a / self.nx) as i64);
            let (bx, by) = ((b % self.nx) as i64, (b / self.nx) as i64);
            (ax - bx).pow(2) + (ay - by).pow(2)
        };
        while let Some(k) = queue.pop_front() {
            let (i, j) = ((k % self.nx) as i64, (k / self.nx) as i64);
            let seed = nearest[k] as usize;
            for (dx, dy) in [
                (-1, 0),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (1, 1),
                (-1, 1),
                (1, -1),
            ] {
                let (x, y) = (i + dx, j + dy);
                if !((0..nx).contains(&x) && (0..ny).contains(&y)) {
                    continue;
                }
                let n = (y * nx + x) as usize;
                let old = nearest[n];
                if old == u32::MAX || d2(n, seed) < d2(n, old as usize) {
                    nearest[n] = seed as u32;
                    queue.push_back(n);
                }
            }
        }
        nearest
    }

    /// The centre of the walkable cell nearest `p`, when one is within `radius` metres (`p` itself
    /// when inside).
    pub fn snap(&self, p: [f64; 2], radius: f64) -> Option<[f64; 2]> {
        if self.contains(p) {
            return Some(p);
        }
        let c = self.nearest_of(self.index(p)?)?;
        let d = ((c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2)).sqrt();
        (d <= radius).then_some(c)
    }

    /// The centre of the walkable cell nearest `p`; off the raster, the one nearest the raster's
    /// closest cell (`None` when no cell is walkable).
    pub fn nearest(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        let clamp =
            |v: f64, o: f64, n: usize| ((v - o) / self.cell).floor().clamp(0.0, n as f64 - 1.0);
        let i = clamp(p[0], self.origin[0], self.nx) as usize;
        let j = clamp(p[1], self.origin[1], self.ny) as usize;
        self.nearest_of(j * self.nx + i)
    }

    fn nearest_of(&self, cell: usize) -> Option<[f64; 2]> {
        let k = *self.nearest.get(cell)?;
        if k == u32::MAX {
            return None;
        }
        Some(self.centre(k as usize))
    }

    /// The centre of cell `k` (row-major, rows at increasing y).
    fn centre(&self, k: usize) -> [f64; 2] {
        let (i, j) = (k % self.nx, k / self.nx);
        [
            self.origin[0] + (i as f64 + 0.5) * self.cell,
            self.origin[1] + (j as f64 + 0.5) * self.cell,
        ]
    }

    /// The cells whose centre is inside `rings` (even-odd), by scanlines through the cell centres.
    fn fill(&self, rings: &[Vec<[f64; 2]>]) -> Vec<bool> {
        let mut out = vec![false; self.nx * self.ny];
        let mut xs = Vec::new();
        for j in 0..self.ny {
            let y = self.origin[1] + (j as f64 + 0.5) * self.cell;
            xs.clear();
            for r in rings {
                for k in 0..r.len() {
                    let (p, q) = (r[k], r[(k + 1) % r.len()]);
                    if (p[1] <= y) != (q[1] <= y) {
                        xs.push(p[0] + (y - p[1]) * (q[0] - p[0]) / (q[1] - p[1]));
                    }
                }
            }
            xs.sort_by(f64::total_cmp);
            for span in xs.chunks_exact(2) {
                let from = ((span[0] - self.origin[0]) / self.cell - 0.5)
                    .ceil()
                    .max(0.0) as usize;
                let to = ((span[1] - self.origin[0]) / self.cell - 0.5).floor();
                if to < 0.0 {
                    continue;
                }
                for i in from..=(to as usize).min(self.nx - 1) {
                    out[j * self.nx + i] = true;
                }
            }
        }
        out
    }

    /// The inside, grown by a disc of `radius` metres.
    fn dilate(&self, radius: f64) -> Vec<bool> {
        let r = (radius / self.cell).round() as i64;
        let disc: Vec<(i64, i64)> = (-r..=r)
            .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
            .filter(|(dx, dy)| dx * dx + dy * dy <= r * r)
            .collect();
        let mut out = self.inside.clone();
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        for j in 0..ny {
            for i in 0..nx {
                if !self.inside[(j * nx + i) as usize] {
                    continue;
                }
                for (dx, dy) in &disc {
                    let (x, y) = (i + dx, j + dy);
                    if (0..nx).contains(&x) && (0..ny).contains(&y) {
                        out[(y * nx + x) as usize] = true;
                    }
                }
            }
        }
        out
    }

    fn index(&self, p: [f64; 2]) -> Option<usize> {
        let i = ((p[0] - self.origin[0]) / self.cell).floor();
        let j = ((p[1] - self.origin[1]) / self.cell).floor();
        let ok = i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny;
        ok.then(|| j as usize * self.nx + i as usize)
    }

    /// Whether `p` is in the walkable area.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.index(p).is_some_and(|k| self.inside[k])
    }

    /// Whether `p` is within the tolerance of the walkable area.
    pub fn is_near(&self, p: [f64; 2]) -> bool {
        self.index(p).is_some_and(|k| self.near[k])
    }

    /// Whether the straight step `a -> b` stays within the tolerance of the area: sampled every half
    /// cell, so it cannot jump a wall thicker than that.
    pub fn step_ok(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = (2.0 * len / self.cell).ceil().max(1.0) as usize;
        (1..=n).all(|k| {
            let f = k as f64 / n as f64;
            self.is_near([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])])
        })
    }

    /// The area as a distance field for Ceres users (`cpp/rfslam/walkable_area.h`): the format line,
    /// `origin_x origin_y cell nx ny`, then per row of cells (increasing y) each cell centre's distance
    /// to the nearest walkable cell's centre, 0 inside, to the centimetre. `None` for a raster over
    /// `MAX_FIELD_CELLS`, whose text would pass 20 MB.
    pub fn distance_field(&self) -> Option<String> {
        use std::fmt::Write;
        if self.nx * self.ny > MAX_FIELD_CELLS {
            return None;
        }
        let mut out = String::from(
            "# rfslam walkable-area distance field (docs/FLOOR_PLAN.md): per cell centre, the distance (m) to the\n\
             # nearest walkable cell's centre, 0 inside; rows of cells at increasing y\n\
             rfslam-walkable-distance 1\n",
        );
        let [ox, oy] = self.origin;
        let _ = writeln!(out, "{ox} {oy} {} {} {}", self.cell, self.nx, self.ny);
        for j in 0..self.ny {
            for i in 0..self.nx {
                let k = j * self.nx + i;
                let d = match (self.inside[k], self.nearest_of(k)) {
                    (true, _) | (false, None) => 0.0,
                    (false, Some([x, y])) => {
                        let c = self.centre(k);
                        (x - c[0]).hypot(y - c[1])
                    }
                };
                let sep = if i + 1 == self.nx { "\n" } else { " " };
                let _ = write!(out, "{d:.2}{sep}");
            }
        }
        Some(out)
    }

    /// The walkable area's share of the floor outline.
    pub fn share_of_outline(&self) -> f64 {
        let inside = self.inside.iter().filter(|c| **c).count();
        inside as f64 / self.outline_cells.max(1) as f64
    }

    /// The area as rectangles `[x0, y0, x1, y1]`, one per run of walkable cells in a row, for drawing.
    pub fn runs(&self) -> Vec<[f64; 4]> {
        let (c, [ox, oy]) = (self.cell, self.origin);
        let mut out = Vec::new();
        for j in 0..self.ny {
            let row = &self.inside[j * self.nx..(j + 1) * self.nx];
            let mut i = 0;
            while i < self.nx {
                if !row[i] {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < self.nx && row[i] {
                    i += 1;
                }
                let y = oy + j as f64 * c;
                out.push([ox + start as f64 * c, y, ox + i as f64 * c, y + c]);
            }
        }
        out
    }
}

/// The share of `points` inside the area; `None` for no points.
pub fn share_inside(
    area: &WalkableArea,
    points: impl IntoIterator<Item = [f64; 2]>,
) -> Option<f64> {
    let (mut n, mut k) = (0usize, 0usize);
    for p in points {
        n += 1;
        k += usize::from(area.contains(p));
    }
    (n > 0).then(|| k as f64 / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    }

    #[test]
    fn the_area_is_the_outline_minus_the_rooms_not_walkable() {
        let plan = PlanAreas {
            outline: Polygon {
                rings: vec![square(0.0, 0.0, 10.0, 10.0)],
                ..Default::default()
            },
            rooms: vec![
                Polygon {
                    name: "shop".into(),
                    walkable: false,
                    rings: vec![square(0.0, 0.0, 5.0, 10.0)],
                },
                Polygon {
                    name: "escalator".into(),
                    walkable: true,
                    rings: vec![square(5.0, 0.0, 10.0, 2.0)],
                },
            ],
        };
        let a = WalkableArea::new(&plan, 0.25, 0.5);
        assert!(
            (a.share_of_outline() - 0.5).abs() < 0.02,
            "{}",
            a.share_of_outline()
        );
        assert!(a.contains([7.0, 1.0]) && !a.contains([2.0, 5.0]));
        assert!(a.is_near([4.7, 5.0]) && !a.is_near([4.0, 5.0]));
        assert!(a.step_ok([6.0, 5.0], [9.0, 8.0]));
        assert!(
            !a.step_ok([6.0, 5.0], [2.0, 5.0]),
            "through the shop's wall"
        );
        assert_eq!(share_inside(&a, [[7.0, 7.0], [1.0, 1.0]]), Some(0.5));
        let snapped = a.snap([4.0, 5.1], 2.0).unwrap();
        assert!((snapped[0] - 5.125).abs() < 1e-9 && (snapped[1] - 5.125).abs() < 1e-9);
        assert_eq!(a.snap([1.0, 5.0], 2.0), None, "too far");
        assert_eq!(share_inside(&a, []), None);
    }
}
