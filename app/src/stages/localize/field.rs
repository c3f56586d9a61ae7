//! The similarity field: how alike a walk's fingerprint is to the map around a place. The fit's matches
//! (each node's most similar map fingerprints) say where a walk could be, but not where it cannot: a
//! placement that puts a few nodes on their best matches scores well even if its other nodes land where
//! the map looks nothing like them. The field scores every placed node against all map fingerprints
//! near its place, relative to the map as a whole, so that unlike places count against a placement and
//! unmapped ones are neutral.
use super::RadioMap;

/// Map fingerprints' worth of prior in a place's mean: where few map fingerprints lie, the mean is pulled
/// to the map's average, so an unmapped place says nothing either way.
const PRIOR_WEIGHT: f64 = 1.0;

/// Grid cells per kernel standard deviation: the field is rasterised, so a fit's thousands of candidate
/// placements read it in constant time.
const CELLS_PER_SIGMA: f64 = 2.0;

/// The kernel is cut off this many standard deviations out.
const REACH: f64 = 3.0;

/// At most this many raster cells over all of a walk's nodes (4 bytes each): a long walk on a large
/// map gets a coarser grid rather than gigabytes.
const CELL_BUDGET: f64 = 3.2e7;

/// A raster over the map's extent: per walk node, the Gaussian-smoothed sum of its similarity weights
/// to the map's fingerprints; and once, the smoothed count of the map's fingerprints.
pub struct SimilarityField {
    origin: [f64; 2],
    step: f64,
    nx: usize,
    ny: usize,
    /// The kernel-weighted number of map fingerprints around each cell.
    density: Vec<f32>,
    /// Per node, the kernel-weighted sum of its weights `s^power` around each cell (empty: the node
    /// shares no access point with the map).
    weighted: Vec<Vec<f32>>,
    /// Per node, its mean weight over the whole map.
    mean: Vec<f64>,
}

impl SimilarityField {
    /// The field on `map` of a walk whose nodes have the similarities `sims` to it
    /// ([`RadioMap::similarities`], one list per node): weights `s^power`, a Gaussian of `sigma` m.
    pub fn new(map: &RadioMap, sims: &[Vec<(f64, usize)>], power: f64, sigma: f64) -> Self {
        let positions: Vec<[f64; 2]> = (0..map.len()).map(|j| map.position(j)).collect();
        let bounds = |k: usize| {
            positions
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                    (l.min(p[k]), h.max(p[k]))
                })
        };
        let ((x0, x1), (y0, y1)) = (bounds(0), bounds(1));
        let area = if positions.is_empty() {
            0.0
        } else {
            (x1 - x0 + 2.0 * REACH * sigma) * (y1 - y0 + 2.0 * REACH * sigma)
        };
        let step =
            (sigma / CELLS_PER_SIGMA).max((area * (sims.len() + 1) as f64 / CELL_BUDGET).sqrt());
        // The margin keeps the kernel's reach and every position's four splatting cells on the grid.
        let margin = REACH * sigma + 2.0 * step;
        let origin = [x0 - margin, y0 - margin];
        let (nx, ny) = if positions.is_empty() {
            (0, 0)
        } else {
            (
                ((x1 + margin - origin[0]) / step).ceil() as usize + 1,
                ((y1 + margin - origin[1]) / step).ceil() as usize + 1,
            )
        };
        let mut field = SimilarityField {
            origin,
            step,
            nx,
            ny,
            density: Vec::new(),
            weighted: Vec::new(),
            mean: Vec::new(),
        };
        let ones: Vec<(usize, f64)> = (0..positions.len()).map(|j| (j, 1.0)).collect();
        field.density = field.smoothed(&positions, &ones, sigma);
        for node in sims {
            let w: Vec<(usize, f64)> = node
                .iter()
                .filter(|&&(s, _)| s > 0.0)
                .map(|&(s, j)| (j, s.powf(power)))
                .collect();
            let total: f64 = w.iter().map(|&(_, w)| w).sum();
            field.mean.push(total / positions.len().max(1) as f64);
            field.weighted.push(if w.is_empty() {
                Vec::new()
            } else {
                field.smoothed(&positions, &w, sigma)
            });
        }
        field
    }

    /// The weights `(map index, weight)` splatted bilinearly onto the grid, then smoothed by a separable
    /// Gaussian of `sigma` cut at [`REACH`] sigma.
    fn smoothed(&self, positions: &[[f64; 2]], weights: &[(usize, f64)], sigma: f64) -> Vec<f32> {
        let (nx, ny) = (self.nx, self.ny);
        let mut grid = vec![0.0f64; nx * ny];
        for &(j, w) in weights {
            let (gx, gy) = (
                (positions[j][0] - self.origin[0]) / self.step,
                (positions[j][1] - self.origin[1]) / self.step,
            );
            let (x0, y0) = (gx.floor() as usize, gy.floor() as usize);
            let (fx, fy) = (gx - x0 as f64, gy - y0 as f64);
            grid[y0 * nx + x0] += w * (1.0 - fx) * (1.0 - fy);
            grid[y0 * nx + x0 + 1] += w * fx * (1.0 - fy);
            grid[(y0 + 1) * nx + x0] += w * (1.0 - fx) * fy;
            grid[(y0 + 1) * nx + x0 + 1] += w * fx * fy;
        }
        let reach = (REACH * sigma / self.step).ceil() as i64;
        let taps: Vec<f64> = (-reach..=reach)
            .map(|d| {
                let x = d as f64 * self.step;
                (-x * x / (2.0 * sigma * sigma)).exp()
            })
            .collect();
        // One pass of the kernel along lines of `len` cells `stride` apart, the lines `line_stride` apart.
        let blur = |src: &[f64], len: usize, stride: usize, lines: usize, line_stride: usize| {
            let mut out = vec![0.0f64; src.len()];
            for l in 0..lines {
                for i in 0..len {
                    let lo = (i as i64 - reach).max(0) as usize;
                    let hi = ((i as i64 + reach) as usize).min(len - 1);
                    let mut acc = 0.0;
                    for at in lo..=hi {
                        acc += taps[(at as i64 - i as i64 + reach) as usize]
                            * src[l * line_stride + at * stride];
                    }
                    out[l * line_stride + i * stride] = acc;
                }
            }
            out
        };
        let rows = blur(&grid, nx, 1, ny, nx);
        blur(&rows, ny, nx, nx, 1)
            .into_iter()
            .map(|v| v as f32)
            .collect()
    }

    /// `raster` read bilinearly at `q` (0 outside the grid, and on the empty grid of an empty map).
    fn at(&self, raster: &[f32], q: [f64; 2]) -> f64 {
        if self.nx < 2 || self.ny < 2 {
            return 0.0;
        }
        let (gx, gy) = (
            (q[0] - self.origin[0]) / self.step,
            (q[1] - self.origin[1]) / self.step,
        );
        if !(gx >= 0.0 && gy >= 0.0) || gx >= (self.nx - 1) as f64 || gy >= (self.ny - 1) as f64 {
            return 0.0;
        }
        let (x0, y0) = (gx.floor() as usize, gy.floor() as usize);
        let (fx, fy) = (gx - x0 as f64, gy - y0 as f64);
        let v = |x: usize, y: usize| raster[y * self.nx + x] as f64;
        v(x0, y0) * (1.0 - fx) * (1.0 - fy)
            + v(x0 + 1, y0) * fx * (1.0 - fy)
            + v(x0, y0 + 1) * (1.0 - fx) * fy
            + v(x0 + 1, y0 + 1) * fx * fy
    }

    /// The log of node `i`'s kernel-weighted mean weight around `q` over its mean weight on the whole
    /// map: positive where the map there looks like the node, negative where it does not, near zero
    /// where the map has few fingerprints (and zero for a node that hears none of the map's APs).
    pub fn log_ratio(&self, i: usize, q: [f64; 2]) -> f64 {
        let mean = self.mean[i];
        if mean <= 0.0 || self.weighted[i].is_empty() {
            return 0.0;
        }
        let kernel = self.at(&self.density, q).max(0.0);
        let weighted = self.at(&self.weighted[i], q).max(0.0);
        ((weighted + PRIOR_WEIGHT * mean) / (kernel + PRIOR_WEIGHT) / mean).ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::fingerprints::Fingerprint;

    /// Two rooms 20 m apart, each with its own access point heard in ten map fingerprints.
    fn two_rooms() -> RadioMap {
        let mut map = RadioMap::with_measure(&crate::config::FingerprintConfig::default());
        for k in 0..10 {
            let dx = k as f64 * 0.3;
            map.insert([dx, 0.0], Fingerprint::new(vec![1], vec![30.0]));
            map.insert([20.0 + dx, 0.0], Fingerprint::new(vec![2], vec![30.0]));
        }
        map
    }

    #[test]
    fn a_place_like_the_node_scores_above_an_unlike_one_and_an_unmapped_one_is_neutral() {
        let map = two_rooms();
        let node = Fingerprint::new(vec![1], vec![30.0]);
        let field = SimilarityField::new(&map, &[map.similarities(&node)], 8.0, 2.0);
        let (like, unlike, empty) = (
            field.log_ratio(0, [1.5, 0.0]),
            field.log_ratio(0, [21.5, 0.0]),
            field.log_ratio(0, [0.0, 60.0]),
        );
        // Alike everywhere in room 1, half the map: the mean weight is 1/2, so about ln 2 there.
        assert!((like - 2f64.ln()).abs() < 0.1, "{like}");
        // Room 2 is unlike it: about nine fingerprints' worth of weight 0 and one of prior at the
        // mean, so about ln(1/10).
        assert!((unlike - 0.1f64.ln()).abs() < 0.1, "{unlike}");
        assert!(empty.abs() < 1e-12, "{empty}");
    }

    #[test]
    fn the_raster_reads_what_the_kernel_sums_give() {
        // A map of 200 fingerprints scattered over 30 x 20 m, two APs whose strengths vary across it.
        let mut map = RadioMap::with_measure(&crate::config::FingerprintConfig::default());
        let mut positions = Vec::new();
        for k in 0..200u32 {
            let (x, y) = ((k * 37 % 300) as f64 / 10.0, (k * 53 % 200) as f64 / 10.0);
            positions.push([x, y]);
            let a = 10.0 + x as f32;
            let b = 10.0 + y as f32;
            map.insert([x, y], Fingerprint::new(vec![1, 2], vec![a, b]));
        }
        let node = Fingerprint::new(vec![1, 2], vec![30.0, 12.0]);
        let sims = map.similarities(&node);
        let (power, sigma) = (8.0, 3.5);
        let field = SimilarityField::new(&map, std::slice::from_ref(&sims), power, sigma);
        let mean = sims.iter().map(|&(s, _)| s.powf(power)).sum::<f64>() / map.len() as f64;
        for q in [[5.0, 5.0], [15.3, 9.7], [28.0, 2.0], [0.5, 19.0]] {
            let (mut k, mut kw) = (0.0, 0.0);
            for &(s, j) in &sims {
                let p = positions[j];
                let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
                if d2 <= (REACH * sigma).powi(2) {
                    let g = (-d2 / (2.0 * sigma * sigma)).exp();
                    k += g;
                    kw += g * s.powf(power);
                }
            }
            let exact = ((kw + PRIOR_WEIGHT * mean) / (k + PRIOR_WEIGHT) / mean).ln();
            let read = field.log_ratio(0, q);
            assert!((read - exact).abs() < 0.05, "{q:?}: {read} against {exact}");
        }
    }

    #[test]
    fn an_empty_map_gives_a_neutral_field() {
        let map = RadioMap::with_measure(&crate::config::FingerprintConfig::default());
        let node = Fingerprint::new(vec![1], vec![30.0]);
        let field = SimilarityField::new(&map, &[map.similarities(&node)], 8.0, 2.0);
        assert_eq!(field.log_ratio(0, [0.0, 0.0]), 0.0);
        assert_eq!(field.at(&field.density, [0.0, 0.0]), 0.0);
    }

    #[test]
    fn a_node_that_hears_none_of_the_map_scores_zero() {
        let map = two_rooms();
        let deaf = Fingerprint::new(vec![9], vec![30.0]);
        let field = SimilarityField::new(&map, &[map.similarities(&deaf)], 8.0, 2.0);
        assert_eq!(field.log_ratio(0, [1.5, 0.0]), 0.0);
    }
}
