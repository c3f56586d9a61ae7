use super::*;
use crate::stages::motion::test_tracks::pdr_track;

/// A fingerprint at `p` from APs every 2 m along the corridor (y = 10.5), heard within ~10 m: a
/// fingerprint that changes within a metre or two, as real ones do (a smooth field would make every
/// match near-identical and the refit a density estimate).
fn fingerprint_at(p: [f64; 2]) -> Fingerprint {
    let (mut ids, mut values) = (Vec::new(), Vec::new());
    for k in 0..=30 {
        let d = (p[0] - 2.0 * k as f64).hypot(p[1] - 10.5).max(0.5);
        let rss = -30.0 - 40.0 * d.log10();
        if rss > -70.0 {
            ids.push(k as u32);
            values.push((rss + 75.0) as f32);
        }
    }
    Fingerprint::new(ids, values)
}

/// Where four walks east along one corridor (y = 10) went, a node per metre over 40 m, starting at
/// x = 10.3 (`b`), 10, 9.7 and 10.15 (no two nodes at one place: identical fingerprints would outweigh
/// everything).
fn truth() -> Vec<Vec<[f64; 2]>> {
    [10.3, 10.0, 9.7, 10.15]
        .iter()
        .map(|x0| (0..=40).map(|k| [x0 + k as f64, 10.0]).collect())
        .collect()
}

/// The four walks: `b` (walk 0) as its PDR left it, rotated by 0.1 rad and shortened by 8 % about its
/// start; the others where they walked.
fn walks() -> (Vec<Track>, Vec<Vec<Fingerprint>>, Vec<Vec<Pose2>>) {
    let truth = truth();
    let wrong = WalkMove {
        rotation: 0.1,
        scale: 0.92,
        translation: [0.0, 0.0],
    };
    let est = truth
        .iter()
        .enumerate()
        .map(|(w, walk)| {
            let m = if w == 0 { wrong } else { WalkMove::IDENTITY };
            walk.iter()
                .map(|p| m.apply(walk[0], &Pose2::new(p[0], p[1], 0.0)))
                .collect()
        })
        .collect();
    let tracks = truth.iter().map(|w| pdr_track(w, 0.0)).collect();
    let fps = truth
        .iter()
        .map(|w| w.iter().map(|p| fingerprint_at(*p)).collect())
        .collect();
    (tracks, fps, est)
}

#[test]
fn a_walk_is_turned_and_stretched_onto_the_others() {
    let (tracks, fps, est) = walks();
    let cfg = RefitConfig {
        enabled: Some(true),
        damping: 0.0,
        ..Default::default()
    };
    let matches = matches_of(&tracks, &fps, &cfg);
    assert!(matches[0].iter().all(|m| !m.is_empty()));
    let kernel = kernel_of(&cfg);
    let m = fit_move(0, &est, &matches[0], &[], &kernel, &cfg, None).unwrap();
    // The inverse of what the PDR did: -0.1 rad and 1 / 0.92 = 1.087 (the priors pull a little
    // towards the identity).
    assert!((m.rotation + 0.1).abs() < 0.02, "{m:?}");
    assert!((m.scale - 1.087).abs() < 0.03, "{m:?}");
    let pivot = [est[0][0].x, est[0][0].y];
    let end = m.apply(pivot, est[0].last().unwrap());
    let truth = *truth()[0].last().unwrap();
    assert!((end.x - truth[0]).hypot(end.y - truth[1]) < 1.0, "{end:?}");
}

#[test]
fn a_tie_alone_turns_and_stretches_a_walk() {
    // No fingerprint matches at all: only walk 0's end tied to walk 1's end (x = 50, where walk 0
    // truly ended at 50.3), as a chain link to the next walk's start would.
    let (_, _, est) = walks();
    let cfg = RefitConfig {
        enabled: Some(true),
        damping: 0.0,
        ..Default::default()
    };
    let tie = Tie {
        node: 40,
        other: 1,
        other_node: 40,
        sigma: 0.5,
    };
    let m = fit_move(
        0,
        &est,
        &vec![Vec::new(); 41],
        &[tie],
        &kernel_of(&cfg),
        &cfg,
        None,
    )
    .unwrap();
    let pivot = [est[0][0].x, est[0][0].y];
    let end = m.apply(pivot, &est[0][40]);
    assert!((end.x - 50.0).hypot(end.y - 10.0) < 0.5, "{end:?} {m:?}");
    assert!((m.rotation + 0.1).abs() < 0.03 && m.scale > 1.05, "{m:?}");
}

#[test]
fn the_move_stays_within_two_prior_deviations() {
    // Priors far tighter than the walk's error (0.1 rad, 8 %): the matches pull it all the way, but
    // the search must stop at the box's edge, +-2 deviations.
    let (tracks, fps, est) = walks();
    let cfg = RefitConfig {
        enabled: Some(true),
        damping: 0.0,
        rotation_sigma: 0.01,
        scale_sigma: 0.01,
        translation_sigma: 0.1,
        ..Default::default()
    };
    let matches = matches_of(&tracks, &fps, &cfg);
    let kernel = kernel_of(&cfg);
    let m = fit_move(0, &est, &matches[0], &[], &kernel, &cfg, None).unwrap();
    assert!(m.rotation.abs() <= 0.02 + 1e-9, "{m:?}");
    assert!((m.scale - 1.0).abs() <= 0.02 + 1e-9, "{m:?}");
    assert!(m.translation.iter().all(|t| t.abs() <= 0.2 + 1e-9), "{m:?}");
    // And it goes as far as the box lets it: the matches outweigh such tight priors.
    assert!(m.rotation < -0.015 && m.scale > 1.015, "{m:?}");
}

#[test]
fn the_refit_brings_the_walks_nearer_where_they_walked() {
    let (tracks, fps, est) = walks();
    let truth = truth();
    let mean_error = |walks: &[Vec<Pose2>]| {
        let e: Vec<f64> = walks
            .iter()
            .flatten()
            .zip(truth.iter().flatten())
            .map(|(p, t)| (p.x - t[0]).hypot(p.y - t[1]))
            .collect();
        e.iter().sum::<f64>() / e.len() as f64
    };
    let cfg = RefitConfig {
        enabled: Some(true),
        ..Default::default()
    };
    let (moved, report) = refit(&tracks, &est, &fps, &[], &cfg, None);
    let (before, after) = (mean_error(&est), mean_error(&moved));
    // Measured: 0.62 -> 0.43 m, the wrong walk moving half way (damping 0.5) and the others staying
    // within 0.2 m of where they walked.
    assert!(after < 0.75 * before, "{before} -> {after} m");
    for m in &report.moves[1..] {
        assert!(
            m.rotation.abs() < 0.01
                && (m.scale - 1.0).abs() < 0.01
                && m.translation[0].hypot(m.translation[1]) < 0.2,
            "{m:?}"
        );
    }
}

#[test]
fn the_common_scale_is_the_fitted_median_and_is_divided_out() {
    let (tracks, fps, est) = walks();
    let free = RefitConfig {
        enabled: Some(true),
        damping: 0.0,
        keep_common_scale: false,
        ..Default::default()
    };
    let kept = RefitConfig {
        keep_common_scale: true,
        ..free.clone()
    };
    let (_, f) = refit(&tracks, &est, &fps, &[], &free, None);
    let (_, k) = refit(&tracks, &est, &fps, &[], &kept, None);
    let mut scales: Vec<f64> = f.moves.iter().map(|m| m.scale).collect();
    scales.sort_by(f64::total_cmp);
    // Four walks: the median is the mean of the middle two, right walks' scales (the wrong one's
    // 1.087 does not move it).
    assert_eq!(scales.len(), 4);
    assert_eq!(f.common_scale, 0.5 * (scales[1] + scales[2]));
    assert!((f.common_scale - 1.0).abs() < 0.01, "{}", f.common_scale);
    assert!(!f.common_scale_divided && k.common_scale_divided);
    for (a, b) in f.moves.iter().zip(&k.moves) {
        assert!(
            (b.scale - a.scale / f.common_scale).abs() < 1e-12,
            "{a:?} {b:?}"
        );
        assert_eq!(a.rotation, b.rotation);
    }
    // No walk fitted (no match, no tie): the common scale is 1 and every walk stays.
    let none = vec![Vec::new(); tracks.len()];
    let empty: Vec<Vec<Fingerprint>> = fps
        .iter()
        .map(|w| vec![Fingerprint::default(); w.len()])
        .collect();
    let (moved, r) = refit(&tracks, &est, &empty, &none, &kept, None);
    assert_eq!(r.common_scale, 1.0);
    assert_eq!(moved, est);
}

#[test]
fn damping_moves_each_walk_part_of_the_way() {
    let (tracks, fps, est) = walks();
    let full = RefitConfig {
        enabled: Some(true),
        damping: 0.0,
        ..Default::default()
    };
    let half = RefitConfig {
        damping: 0.5,
        ..full.clone()
    };
    let (_, f) = refit(&tracks, &est, &fps, &[], &full, None);
    let (moved, h) = refit(&tracks, &est, &fps, &[], &half, None);
    assert!((h.moves[0].rotation - 0.5 * f.moves[0].rotation).abs() < 1e-12);
    assert!((h.moves[0].scale - 1.0 - 0.5 * (f.moves[0].scale - 1.0)).abs() < 1e-12);
    assert!(h.mean_shift > 0.0 && h.mean_shift < f.mean_shift);
    assert_eq!(moved[0].len(), est[0].len());
    // A walk's first node is its pivot: only the translation moves it.
    let t = h.moves[0].translation;
    assert!(
        ((moved[0][0].x - est[0][0].x) - t[0]).abs() < 1e-9
            && ((moved[0][0].y - est[0][0].y) - t[1]).abs() < 1e-9
    );
}
