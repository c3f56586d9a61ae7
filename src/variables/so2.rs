//! Planar rotations. The graph stores headings as plain angles; this is the one place that wraps them.
use std::f64::consts::PI;

/// Wraps an angle to `[-pi, pi)`.
///
/// The same formula is used by the C++ residual (`cpp/rfslam/pose_graph_2d.h`) so both backends see the
/// same numbers.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * PI;
    a - two_pi * ((a + PI) / two_pi).floor()
}

/// Circular mean of angles, `None` when there are none or they cancel out exactly.
pub fn circular_mean(angles: impl Iterator<Item = f64>) -> Option<f64> {
    weighted_circular_mean(angles.map(|a| (a, 1.0)))
}

/// Circular mean of `(angle, weight)`, `None` when there are none or they cancel out exactly.
pub fn weighted_circular_mean(items: impl Iterator<Item = (f64, f64)>) -> Option<f64> {
    let (mut s, mut c) = (0.0, 0.0);
    for (a, w) in items {
        s += w * a.sin();
        c += w * a.cos();
    }
    (s != 0.0 || c != 0.0).then(|| s.atan2(c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circular_means_cross_the_wrap() {
        let m = circular_mean([3.1, -3.1].into_iter()).unwrap();
        assert!((m.abs() - PI).abs() < 1e-9, "{m}");
        assert_eq!(circular_mean(std::iter::empty()), None);
        // Three times the weight at 0.3 as at -0.3: the mean leans to 0.3.
        let w = weighted_circular_mean([(0.3, 3.0), (-0.3, 1.0)].into_iter()).unwrap();
        assert!(w > 0.1 && w < 0.3, "{w}");
    }

    #[test]
    fn wraps_into_half_open_interval() {
        assert_eq!(wrap_angle(0.0), 0.0);
        assert!((wrap_angle(3.0 * PI) - (-PI)).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI) - (-PI)).abs() < 1e-12);
        assert!((wrap_angle(PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_angle(-PI - 0.1) - (PI - 0.1)).abs() < 1e-12);
        assert!((wrap_angle(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-12);
    }
}
