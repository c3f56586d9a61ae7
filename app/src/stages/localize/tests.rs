use super::*;
use crate::stages::motion::test_tracks::pdr_track;

/// A fingerprint at `p` from APs on a 10 m grid over 60 m x 40 m (log-distance path loss).
pub(crate) fn fingerprint_at(p: [f64; 2]) -> Fingerprint {
    let (mut ids, mut values) = (Vec::new(), Vec::new());
    for (k, (i, j)) in (0..7).flat_map(|i| (0..5).map(move |j| (i, j))).enumerate() {
        let d = ((p[0] - 10.0 * i as f64).powi(2) + (p[1] - 10.0 * j as f64).powi(2))
            .sqrt()
            .max(1.0);
        let rss = -30.0 - 30.0 * d.log10();
        if rss > -80.0 {
            ids.push(k as u32);
            values.push((rss + 100.0) as f32);
        }
    }
    Fingerprint::new(ids, values)
}

/// An L-shaped walk: 30 m east along y = 10, then 15 m north along x = 40, a node per metre.
fn l_walk() -> Vec<[f64; 2]> {
    let east = (0..=30).map(|k| [10.0 + k as f64, 10.0]);
    let north = (1..=15).map(|k| [40.0, 10.0 + k as f64]);
    east.chain(north).collect()
}

/// A map of fingerprints every 0.5 m along both corridors of the L.
fn corridor_map() -> RadioMap {
    let mut map = RadioMap::default();
    for k in 0..=80 {
        let p = [5.0 + 0.5 * k as f64, 10.0];
        map.insert(p, fingerprint_at(p));
    }
    for k in 1..=50 {
        let p = [40.0, 10.0 + 0.5 * k as f64];
        map.insert(p, fingerprint_at(p));
    }
    map
}

#[test]
fn a_walk_is_fitted_rigidly_then_placed_on_the_map() {
    let truth = l_walk();
    // A compass 0.12 rad off: the fit must find the rotation as well as the translation.
    let track = pdr_track(&truth, -0.12);
    let fps: Vec<Fingerprint> = truth.iter().map(|p| fingerprint_at(*p)).collect();
    let map = corridor_map();
    let l = localize(&track, &fps, &map, &LocalizeConfig::default()).unwrap();
    assert!(
        (l.fit.rotation - 0.12).abs() < 0.03,
        "rotation {}",
        l.fit.rotation
    );
    assert_eq!(l.matched, truth.len());
    let errors: Vec<f64> = l
        .poses
        .iter()
        .zip(&truth)
        .map(|(p, t)| (p.x - t[0]).hypot(p.y - t[1]))
        .collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let max = errors.iter().copied().fold(0.0, f64::max);
    // Measured: mean 0.34 m, max 0.71 m at the walk's far end, where the biased compass prior still
    // pulls (the PDR rotated by 0.12 rad about its start is 4 m off there).
    assert!(mean < 0.45 && max < 1.0, "mean {mean} m, max {max} m");
}

#[test]
fn a_walk_that_fits_two_places_has_no_margin() {
    let truth = l_walk();
    let track = pdr_track(&truth, 0.0);
    let fps: Vec<Fingerprint> = truth.iter().map(|p| fingerprint_at(*p)).collect();
    let opts = LocalizeConfig::default();
    let one = corridor_map();
    let fit = localize(&track, &fps, &one, &opts).unwrap().fit;
    // Its one place: no match suggests another (an infinite margin).
    assert_eq!(fit.margin, f64::INFINITY);
    // The same corridors again 60 m east, with the same fingerprints: two places fit as well.
    let mut two = one.clone();
    for k in 0..one.len() {
        let p = one.position(k);
        two.insert([p[0] + 60.0, p[1]], one.fingerprint(k).clone());
    }
    let fit = localize(&track, &fps, &two, &opts).unwrap().fit;
    assert!(fit.margin.abs() < 1.0, "{}", fit.margin);
}

#[test]
fn a_tie_places_a_walk_the_map_cannot() {
    // A walk heard nowhere on the map, its start held at a known place (a chain link): it is placed
    // there, its PDR unbent.
    let truth = l_walk();
    let track = pdr_track(&truth, 0.0);
    let deaf: Vec<Fingerprint> = truth.iter().map(|_| Fingerprint::default()).collect();
    // Off the 1 m grid of the fit's candidates, so no rotation fits it exactly.
    let tie = PlaceTie {
        node: 0,
        position: [truth[0][0] + 0.37, truth[0][1] - 0.21],
        sigma: 2.0,
    };
    let opts = LocalizeConfig::default();
    let l = localize_tied(&track, &deaf, &corridor_map(), &[tie], &opts).unwrap();
    assert_eq!(l.matched, 0);
    assert!(l.fit.rotation.abs() < 0.02, "{}", l.fit.rotation);
    for (p, t) in l.poses.iter().zip(&truth) {
        assert!(
            (p.x - t[0] - 0.37).hypot(p.y - t[1] + 0.21) < 0.6,
            "{p:?} vs {t:?}"
        );
    }
    // Without the tie it cannot be placed.
    assert!(localize(&track, &deaf, &corridor_map(), &opts).is_err());
}

#[test]
fn the_fit_rotation_stays_within_the_searched_range() {
    // A compass 0.5 rad off, beyond the +-0.3 searched: the refinement must not walk past the bound
    // (it used to, by half a step at a time).
    let truth = l_walk();
    let track = pdr_track(&truth, -0.5);
    let fps: Vec<Fingerprint> = truth.iter().map(|p| fingerprint_at(*p)).collect();
    let map = corridor_map();
    let opts = LocalizeConfig::default();
    let matches: Matches = fps
        .iter()
        .map(|f| map.nearest(f, opts.matches, 0.0))
        .collect();
    let fit = fit_walk(&track, &matches, &map, None, &[], &opts).unwrap();
    assert!(
        (fit.rotation - opts.max_rotation).abs() < 1e-9,
        "rotation {}",
        fit.rotation
    );
}

#[test]
fn the_map_uncertainty_widens_and_lowers_the_kernel() {
    let mut map = RadioMap::default();
    map.insert([0.0, 0.0], fingerprint_at([0.0, 0.0]));
    let plain = LocalizeConfig::default().kernel();
    let on = Kernel {
        map_uncertainty: true,
        ..plain
    };
    // Without covariances (or with the option off) it is the plain kernel.
    for d in [[0.0, 0.0], [1.0, 2.0]] {
        let d2 = d[0] * d[0] + d[1] * d[1];
        assert_eq!(spatial_at(&on, &map, 0, d), plain.spatial(d2));
    }
    // A map position known to 2 m^2 (xx 3, yy 1): sigma^2 / (sigma^2 + 2) at the place itself, and
    // a wider fall-off, so that 4 m away it supports more than the plain kernel.
    map.covariances.push([3.0, 0.5, 1.0]);
    let s2 = plain.sigma * plain.sigma;
    assert!((spatial_at(&on, &map, 0, [0.0, 0.0]) - s2 / (s2 + 2.0)).abs() < 1e-12);
    assert_eq!(spatial_at(&plain, &map, 0, [1.0, 0.0]), plain.spatial(1.0));
    assert!(spatial_at(&on, &map, 0, [4.0, 0.0]) > plain.spatial(16.0));
}

#[test]
fn a_walk_that_matches_nothing_is_an_error() {
    let track = pdr_track(&l_walk(), 0.0);
    let fps = vec![Fingerprint::new(vec![99], vec![20.0]); track.nodes.len()];
    let err = localize(&track, &fps, &corridor_map(), &LocalizeConfig::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("walker") && err.contains("matches the map"),
        "{err}"
    );
    // It shares no access point with the map: the error says so (a map of another floor).
    assert!(
        err.contains("hears none of the map's access points"),
        "{err}"
    );
    let map = corridor_map();
    assert!(map.hears(0) && !map.hears(99));
}
