//! Walk-pair offset consensus, shared by the consensus loops and the placement under unknown starts:
//! of the offsets a pair of walks' matches propose, the densest ball is taken as their agreement.
//! Scores differ by user (a count, or a sum of similarities), so the caller gives it.

/// The ball of `radius` around one of `offsets` (its seed) whose members score best by `score`, with
/// its members in index order; the first best wins, so the choice is deterministic. None for no
/// offsets.
pub fn densest_ball(
    offsets: &[[f64; 2]],
    radius: f64,
    score: impl Fn(&[usize]) -> f64,
) -> Option<(usize, Vec<usize>)> {
    let r2 = radius * radius;
    let ball = |i: usize| -> Vec<usize> {
        let c = offsets[i];
        (0..offsets.len())
            .filter(|&j| (c[0] - offsets[j][0]).powi(2) + (c[1] - offsets[j][1]).powi(2) <= r2)
            .collect()
    };
    let mut seed = None;
    let mut best = f64::NEG_INFINITY;
    for i in 0..offsets.len() {
        let s = score(&ball(i));
        if s > best {
            (seed, best) = (Some(i), s);
        }
    }
    seed.map(|i| (i, ball(i)))
}

/// How many distinct values `key` takes over `items`: one fingerprint matching several neighbouring
/// nodes of the other walk is one piece of evidence, not several.
pub fn distinct<T, K: Ord>(items: impl IntoIterator<Item = T>, key: impl Fn(T) -> K) -> usize {
    let mut v: Vec<K> = items.into_iter().map(key).collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_densest_ball_wins_and_ties_go_to_the_first() {
        let offsets = [
            [0.0, 0.0],
            [10.0, 0.0],
            [10.5, 0.0],
            [11.0, 0.0],
            [0.2, 0.0],
        ];
        let count = |m: &[usize]| m.len() as f64;
        assert_eq!(densest_ball(&offsets, 1.0, count), Some((1, vec![1, 2, 3])));
        assert_eq!(densest_ball(&offsets[..2], 1.0, count), Some((0, vec![0])));
        assert_eq!(densest_ball(&[], 1.0, count), None);
        assert_eq!(distinct([3, 1, 3, 2], |x| x), 3);
    }
}
