//! The simulated building: the corridor grid, its walls, the access points with their shadowing fields
//! (the mobile hotspots walk as the walkers do: `motion`).
use super::SimConfig;
use crate::dataset::BssidTable;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// A smooth random field (sum of random plane waves), unit variance.
pub(super) struct Field {
    waves: Vec<(f64, f64, f64)>,
}

impl Field {
    pub(super) fn new(rng: &mut ChaCha8Rng, length: f64) -> Self {
        let waves = (0..8)
            .map(|_| {
                let dir = rng.random_range(0.0..TAU);
                let k = TAU / (length * rng.random_range(1.0..3.0));
                (k * dir.cos(), k * dir.sin(), rng.random_range(0.0..TAU))
            })
            .collect();
        Field { waves }
    }

    pub(super) fn at(&self, x: f64, y: f64) -> f64 {
        let s: f64 = self
            .waves
            .iter()
            .map(|(kx, ky, ph)| (kx * x + ky * y + ph).cos())
            .sum();
        s * (2.0 / self.waves.len() as f64).sqrt()
    }
}

pub(super) struct Ap {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) shadow: Field,
}

/// The corridor grid's intersections.
pub(super) fn intersections(cfg: &SimConfig) -> (Vec<f64>, Vec<f64>) {
    // A spacing below a metre would mean corridors everywhere (and zero, an endless grid).
    let (sx, sy) = (
        cfg.corridor_spacing[0].max(1.0),
        cfg.corridor_spacing[1].max(1.0),
    );
    let xs: Vec<f64> = (0..)
        .map(|k| k as f64 * sx)
        .take_while(|x| *x <= cfg.width + 1e-9)
        .collect();
    let ys: Vec<f64> = (0..)
        .map(|k| k as f64 * sy)
        .take_while(|y| *y <= cfg.height + 1e-9)
        .collect();
    (xs, ys)
}

/// The building's walls: the outer walls, and between the corridors concrete rooms (each block of the
/// corridor grid walled in and split in two) or, every fourth block, open space.
pub fn walls(cfg: &SimConfig) -> Vec<([f64; 2], [f64; 2])> {
    let (xs, ys) = intersections(cfg);
    let c = cfg.corridor_width / 2.0;
    let rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
        [
            ([x0, y0], [x1, y0]),
            ([x1, y0], [x1, y1]),
            ([x1, y1], [x0, y1]),
            ([x0, y1], [x0, y0]),
        ]
    };
    let mut out = rect(-c, -c, cfg.width + c, cfg.height + c).to_vec();
    for i in 0..xs.len().saturating_sub(1) {
        for j in 0..ys.len().saturating_sub(1) {
            let (x0, x1, y0, y1) = (xs[i] + c, xs[i + 1] - c, ys[j] + c, ys[j + 1] - c);
            if (i + 2 * j) % 4 == 3 || x1 <= x0 || y1 <= y0 {
                continue;
            }
            out.extend(rect(x0, y0, x1, y1));
            let xm = (x0 + x1) / 2.0;
            out.push(([xm, y0], [xm, y1]));
        }
    }
    out
}

/// Whether segments `a-b` and `c-d` cross (touching counts).
pub(super) fn crosses(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0
}

/// The fixed access points, placed at random over the floor and 10 m around it, each with its own
/// shadowing field; their BSSIDs are interned first, `bssids_per_ap` each, so BSSID id
/// `k * bssids_per_ap + j` is access point k's j-th (with one BSSID an AP, id k is AP k).
pub(super) fn access_points(
    cfg: &SimConfig,
    rng: &mut ChaCha8Rng,
    bssids: &mut BssidTable,
) -> Vec<Ap> {
    (0..cfg.access_points)
        .map(|k| {
            for j in 0..cfg.bssids_per_ap.max(1) {
                bssids.intern(&format!(
                    "02:00:{:02x}:{:02x}:{:02x}:{:02x}",
                    j & 0xff,
                    (k >> 16) & 0xff,
                    (k >> 8) & 0xff,
                    k & 0xff
                ));
            }
            Ap {
                x: rng.random_range(-10.0..cfg.width + 10.0),
                y: rng.random_range(-10.0..cfg.height + 10.0),
                shadow: Field::new(rng, cfg.shadowing_length),
            }
        })
        .collect()
}
