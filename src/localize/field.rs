//! The similarity field: how alike a walk's fingerprint is to the map around a place. The fit's matches
//! (each node's most similar map fingerprints) say where a walk could be, but not where it cannot: a
//! placement that puts a few nodes on their best matches scores well even if its other nodes land where
//! the map looks nothing like them. The field scores every placed node against all map fingerprints
//! near its place, relative to the map as a whole, so that unlike places count against a placement and
//! unmapped ones are neutral.
use super::RadioMap;
use crate::fingerprint::Fingerprint;
use std::collections::BTreeMap;

/// Map fingerprints' worth of prior in a place's mean: where few map fingerprints lie, the mean is pulled
/// to the map's average, so an unmapped place says nothing either way.
const PRIOR_WEIGHT: f64 = 1.0;

/// Per node of a walk, its similarity weights to every map fingerprint, and a grid of the map's positions.
pub struct SimilarityField {
    sigma: f64,
    cell: f64,
    grid: BTreeMap<(i64, i64), Vec<usize>>,
    positions: Vec<[f64; 2]>,
    /// `weights[i][j]`: node `i`'s similarity to map fingerprint `j` raised to the kernel's power.
    weights: Vec<Vec<f32>>,
    /// Node `i`'s mean weight over the whole map (0: it shares no access point with it).
    mean: Vec<f64>,
}

impl SimilarityField {
    /// The field of the walk's fingerprints `fps` on `map`: weights `s^power`, a Gaussian of `sigma` m.
    pub fn new(map: &RadioMap, fps: &[Fingerprint], power: f64, sigma: f64) -> Self {
        let cell = 2.0 * sigma;
        let positions: Vec<[f64; 2]> = (0..map.len()).map(|j| map.position(j)).collect();
        let mut grid: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
        for (j, p) in positions.iter().enumerate() {
            grid.entry(cell_of(*p, cell)).or_default().push(j);
        }
        let weights: Vec<Vec<f32>> = fps
            .iter()
            .map(|f| {
                let mut w = vec![0.0f32; map.len()];
                for (s, j) in map.nearest(f, usize::MAX, f64::NEG_INFINITY) {
                    w[j] = s.max(0.0).powf(power) as f32;
                }
                w
            })
            .collect();
        let mean = weights
            .iter()
            .map(|w| w.iter().map(|&x| x as f64).sum::<f64>() / w.len().max(1) as f64)
            .collect();
        SimilarityField {
            sigma,
            cell,
            grid,
            positions,
            weights,
            mean,
        }
    }

    /// The log of node `i`'s kernel-weighted mean weight around `q` over its mean weight on the whole
    /// map: positive where the map there looks like the node, negative where it does not, near zero
    /// where the map has few fingerprints (and zero for a node that hears none of the map's APs).
    pub fn log_ratio(&self, i: usize, q: [f64; 2]) -> f64 {
        let mean = self.mean[i];
        if mean <= 0.0 {
            return 0.0;
        }
        let (cx, cy) = cell_of(q, self.cell);
        let two_s2 = 2.0 * self.sigma * self.sigma;
        let (mut kernel, mut weighted) = (0.0, 0.0);
        // Cells of 2 sigma: two either side reach past 4 sigma.
        for dx in -2..=2 {
            for dy in -2..=2 {
                let Some(list) = self.grid.get(&(cx + dx, cy + dy)) else {
                    continue;
                };
                for &j in list {
                    let p = self.positions[j];
                    let k = (-((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)) / two_s2).exp();
                    kernel += k;
                    weighted += k * self.weights[i][j] as f64;
                }
            }
        }
        ((weighted + PRIOR_WEIGHT * mean) / (kernel + PRIOR_WEIGHT) / mean).ln()
    }
}

fn cell_of(p: [f64; 2], cell: f64) -> (i64, i64) {
    ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let field = SimilarityField::new(&map, &[node], 8.0, 2.0);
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
    fn a_node_that_hears_none_of_the_map_scores_zero() {
        let map = two_rooms();
        let deaf = Fingerprint::new(vec![9], vec![30.0]);
        let field = SimilarityField::new(&map, &[deaf], 8.0, 2.0);
        assert_eq!(field.log_ratio(0, [1.5, 0.0]), 0.0);
    }
}
