//! Map matching of one walk on a walkable area: a particle filter anchored at the walk's start. Each
//! particle carries a position, a heading offset and a step scale (tight prior: a wide one lets
//! particles stretch a walk into the wrong corridor). A step moves particle `n` by
//! `s_n R(phi_n) d_k + e` (`d_k` the walk's step, `e` noise proportional to its length); a particle
//! whose step leaves the area (a wall crossed) dies, and the living are resampled uniformly. The
//! output is each node's mean over the final particles' ancestries (the genealogy smoother: the
//! forward filter alone lags at every turn).
use super::walkable::WalkableArea;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// The filter's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MatchOptions {
    /// Particles per walk.
    pub particles: usize,
    /// Standard deviation of the step scale about 1.
    pub scale_sigma: f64,
    /// Heading offset random walk, rad per square root of metre walked.
    pub heading_sigma: f64,
    /// Position noise per step, as a fraction of the step's length.
    pub step_sigma: f64,
    /// Spread of the start about the walk's first position, m.
    pub start_sigma: f64,
    /// The random generator's seed (with the walk's index).
    pub seed: u64,
}

/// One walk matched.
#[derive(Clone, Debug, PartialEq)]
pub struct Matched {
    /// The matched position at each point of the path.
    pub positions: Vec<[f64; 2]>,
    /// Steps at which every particle left the area (the step kept unchecked).
    pub lost_steps: usize,
}

#[derive(Clone, Copy)]
struct Particle {
    pos: [f64; 2],
    phi: f64,
    scale: f64,
}

/// Matches `path` (the walk's estimated positions, in order, the first its known start) on `area`.
pub fn match_walk(area: &WalkableArea, path: &[[f64; 2]], o: &MatchOptions, walk: u64) -> Matched {
    let mut rng = ChaCha8Rng::seed_from_u64(o.seed.wrapping_mul(1_000_003).wrapping_add(walk));
    let normal = |rng: &mut ChaCha8Rng| -> f64 { StandardNormal.sample(rng) };
    let n = o.particles.max(1);
    let Some(&start) = path.first() else {
        return Matched {
            positions: Vec::new(),
            lost_steps: 0,
        };
    };
    let mut ps: Vec<Particle> = (0..n)
        .map(|_| Particle {
            pos: [
                start[0] + o.start_sigma * normal(&mut rng),
                start[1] + o.start_sigma * normal(&mut rng),
            ],
            phi: 0.0,
            scale: 1.0 + o.scale_sigma * normal(&mut rng),
        })
        .collect();
    // Per path point, each particle's position and parent (the particle it was resampled from).
    let mut history: Vec<Vec<[f64; 2]>> = vec![ps.iter().map(|p| p.pos).collect()];
    let mut parents: Vec<Vec<u32>> = vec![(0..n as u32).collect()];
    let mut lost_steps = 0;
    let mut moved = ps.clone();
    let mut alive = Vec::with_capacity(n);
    for w in path.windows(2) {
        let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
        alive.clear();
        let mut ends = Vec::new();
        for (k, p) in ps.iter().enumerate() {
            let phi = p.phi + o.heading_sigma * len.sqrt() * normal(&mut rng);
            let (sin, cos) = phi.sin_cos();
            let e = o.step_sigma * len;
            let pos = [
                p.pos[0] + p.scale * (cos * d[0] - sin * d[1]) + e * normal(&mut rng),
                p.pos[1] + p.scale * (sin * d[0] + cos * d[1]) + e * normal(&mut rng),
            ];
            moved[k] = Particle { pos, phi, ..*p };
            if area.step_ok(p.pos, pos) {
                alive.push(k);
            } else if area.is_near(pos) {
                ends.push(k);
            }
        }
        // No step possible: keep those that at least end in the area (a wall the plan has and the
        // building has not, a door), else all.
        if alive.is_empty() {
            lost_steps += 1;
            alive = if ends.is_empty() {
                (0..n).collect()
            } else {
                ends
            };
        }
        let chosen: Vec<u32> = (0..n)
            .map(|_| alive[rng.random_range(0..alive.len())] as u32)
            .collect();
        for (k, &c) in chosen.iter().enumerate() {
            ps[k] = moved[c as usize];
        }
        history.push(ps.iter().map(|p| p.pos).collect());
        parents.push(chosen);
    }
    // Each final particle's ancestry, traced back and averaged.
    let mut sum = vec![[0.0; 2]; path.len()];
    for end in 0..n {
        let mut idx = end;
        for i in (0..path.len()).rev() {
            let p = history[i][idx];
            sum[i][0] += p[0];
            sum[i][1] += p[1];
            idx = parents[i][idx] as usize;
        }
    }
    let positions = sum
        .iter()
        .map(|s| [s[0] / n as f64, s[1] / n as f64])
        .collect();
    Matched {
        positions,
        lost_steps,
    }
}

#[cfg(test)]
mod tests {
    use super::super::walkable::{PlanAreas, Polygon};
    use super::*;

    #[test]
    fn a_walk_drawn_through_a_wall_is_put_back_in_the_corridor() {
        // An L corridor 2 m wide: along y = 1 to x = 20, then up x = 19 to y = 20.
        let outline = vec![[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]];
        let room = vec![[0.0, 2.0], [18.0, 2.0], [18.0, 20.0], [0.0, 20.0]];
        let plan = PlanAreas {
            outline: Polygon {
                rings: vec![outline],
                ..Default::default()
            },
            rooms: vec![Polygon {
                rings: vec![room],
                ..Default::default()
            }],
        };
        let area = WalkableArea::new(&plan, 0.25, 0.3);
        // The walk's estimate: 10 % short, so it turns at x = 17 into the room.
        let mut path: Vec<[f64; 2]> = (0..=24).map(|k| [k as f64 * 0.75, 1.0]).collect();
        path.extend((1..=24).map(|k| [18.0, 1.0 + k as f64 * 0.75]));
        let path: Vec<[f64; 2]> = path.iter().map(|p| [p[0] * 0.95, p[1]]).collect();
        let o = MatchOptions {
            particles: 200,
            scale_sigma: 0.08,
            heading_sigma: 0.02,
            step_sigma: 0.1,
            start_sigma: 0.3,
            seed: 1,
        };
        let m = match_walk(&area, &path, &o, 0);
        let inside = m.positions.iter().filter(|p| area.is_near(**p)).count();
        assert!(inside as f64 >= 0.95 * path.len() as f64, "{inside}");
        assert_eq!(m.lost_steps, 0);
        assert_eq!(m, match_walk(&area, &path, &o, 0), "seeded: the same twice");
    }
}
