//! The physical range of every logged quantity. A finite value far outside it (a sensor glitch, a wrong
//! unit, a corrupted file) would not fail any later stage loudly: 1e308 m overflows an odometry edge, one
//! 1e308 m/s^2 sample flattens a whole walk's step counter. Readers reject such values where they read them,
//! naming the file and line.

/// The weakest RSS any receiver reports, dBm.
pub const RSS_MIN: f64 = -200.0;

/// Faster than any walker runs, m/s: a position stream that moves faster between two rows holds a
/// glitch within the ranges below (one odometry row 1000 km off).
pub const SPEED_MAX: f64 = 20.0;

/// How many steps between consecutive `(t, x, y)` rows (sorted by time) are faster than
/// [`SPEED_MAX`], and the time of the first such step's later row.
pub fn too_fast(rows: impl IntoIterator<Item = (f64, f64, f64)>) -> (usize, Option<f64>) {
    let (mut n, mut first, mut last) = (0, None, None::<(f64, f64, f64)>);
    for (t, x, y) in rows {
        if let Some((t0, x0, y0)) = last {
            // Rows at one time are dropped by the readers; a gap of under 1 ms is not a speed.
            let dt = (t - t0).max(1e-3);
            if (x - x0).hypot(y - y0) > SPEED_MAX * dt {
                n += 1;
                first = first.or(Some(t));
            }
        }
        last = Some((t, x, y));
    }
    (n, first)
}

/// A warning for a position stream that moves faster than anyone walks ([`too_fast`]).
pub(crate) fn warn_fast(
    warnings: &mut Vec<String>,
    file: &std::path::Path,
    rows: impl IntoIterator<Item = (f64, f64, f64)>,
) {
    if let (n @ 1.., Some(t)) = too_fast(rows) {
        warnings.push(format!(
            "{}: {n} row(s) move faster than {} m/s from the row before, the first at t = {t:.3} s: a glitch?",
            file.display(),
            SPEED_MAX
        ));
    }
}

/// A quantity read from a log, with the largest magnitude a phone can report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Seconds since any epoch: up to about year 5000 in Unix seconds (milliseconds or nanoseconds are
    /// beyond it).
    Time,
    /// Metres from the dataset's origin: 1000 km, far beyond any building.
    Coordinate,
    /// Radians: up to 1e6, room for headings accumulated over many turns.
    Angle,
    /// Accelerometer component, m/s^2: 1000 (about 100 g; phone accelerometers saturate at 16-32 g).
    Acceleration,
    /// Received signal strength, dBm: from -200 (no receiver reports less) to 0.
    Rss,
    /// Magnetometer component, uT: 1e4 (phone magnetometers saturate at 1000-5000 uT; the earth's is ~50).
    MagneticField,
    /// Gyroscope component, rad/s: 1000 (phone gyroscopes saturate at 35-70 rad/s).
    AngularRate,
}

impl Quantity {
    /// `None` when `v` is a value the quantity can take, else the reason (for an error message).
    pub fn out_of_range(self, v: f64) -> Option<String> {
        let (ok, reason) = match self {
            Quantity::Time => (v.abs() <= 1e11, "beyond 1e11 s: times are in seconds"),
            Quantity::Coordinate => (v.abs() <= 1e6, "beyond 1e6 m: positions are in metres"),
            Quantity::Angle => (v.abs() <= 1e6, "beyond 1e6 rad: angles are in radians"),
            Quantity::Acceleration => (
                v.abs() <= 1e3,
                "beyond 1000 m/s^2 (about 100 g), more than any phone reports",
            ),
            Quantity::MagneticField => (
                v.abs() <= 1e4,
                "beyond 10000 uT, more than any phone magnetometer reports",
            ),
            Quantity::AngularRate => (
                v.abs() <= 1e3,
                "beyond 1000 rad/s, more than any phone gyroscope reports",
            ),
            Quantity::Rss => (
                (RSS_MIN..=0.0).contains(&v),
                "outside -200..0 dBm: RSS is in dBm, below 0",
            ),
        };
        (!ok).then(|| format!("{} is {reason}", shown(v)))
    }
}

/// `v` for an error message: huge values in short exponent form, as a user would type them.
pub fn shown(v: f64) -> String {
    if v.abs() >= 1e6 || (v != 0.0 && v.abs() < 1e-4) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `message` with every number of more than 15 digits (a huge or tiny value printed in full) `shown`
/// in exponent form: the checks print values as they are, and 1e308 has 309 digits. A digit run that
/// is part of a word (a walk named `phone_1536574302123456789`) is left as it is.
pub fn short_numbers(message: &str) -> String {
    let b = message.as_bytes();
    let wordy = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'"' || c >= 0x80;
    // Whether the digit at `i` continues a word: after a letter, or after a dash that follows one.
    let in_word =
        |i: usize| i > 0 && (wordy(b[i - 1]) || (b[i - 1] == b'-' && i > 1 && wordy(b[i - 2])));
    let (mut out, mut copied, mut i) = (String::with_capacity(message.len()), 0, 0);
    while i < b.len() {
        if !b[i].is_ascii_digit() || in_word(i) {
            i += 1;
            continue;
        }
        let mut end = i;
        while end < b.len() && (b[end].is_ascii_digit() || b[end] == b'.') {
            end += 1;
        }
        while b[end - 1] == b'.' {
            end -= 1;
        }
        let from = i - usize::from(i > 0 && b[i - 1] == b'-');
        let digits = b[i..end].iter().filter(|c| c.is_ascii_digit()).count();
        let ends_word = end < b.len() && wordy(b[end]);
        if let (true, Ok(v)) = (digits > 15 && !ends_word, message[from..end].parse::<f64>()) {
            // Every cut is at an ASCII byte, so at a character boundary.
            out.push_str(&message[copied..from]);
            out.push_str(&shown(v));
            copied = end;
        }
        i = end;
    }
    out.push_str(&message[copied..]);
    out
}

#[cfg(test)]
mod tests {
    use super::Quantity::*;

    #[test]
    fn a_position_that_jumps_is_counted_and_a_walk_is_not() {
        let walk = (0..100).map(|k| (k as f64 * 0.5, k as f64 * 0.7, 0.0));
        assert_eq!(super::too_fast(walk), (0, None));
        // One row 1000 km off: the jump there and the one back.
        let glitch = (0..100).map(|k| {
            (
                k as f64 * 0.5,
                if k == 40 { 1e6 } else { k as f64 * 0.7 },
                0.0,
            )
        });
        assert_eq!(super::too_fast(glitch), (2, Some(20.0)));
    }

    #[test]
    fn values_a_phone_logs_pass_and_glitches_do_not() {
        assert!(Time.out_of_range(1_574_655_841.99).is_none());
        assert!(
            Time.out_of_range(1_574_655_841_990.0).is_some(),
            "milliseconds"
        );
        assert!(Coordinate.out_of_range(-250.0).is_none());
        assert_eq!(
            Coordinate.out_of_range(1e308).unwrap(),
            "1e308 is beyond 1e6 m: positions are in metres"
        );
        assert!(Angle.out_of_range(-37.7).is_none());
        assert!(Acceleration.out_of_range(9.81).is_none());
        assert!(Acceleration.out_of_range(-1e308).is_some());
        assert!(MagneticField.out_of_range(-48.5).is_none());
        assert!(MagneticField.out_of_range(1e5).is_some());
        assert!(AngularRate.out_of_range(3.1).is_none());
        assert!(AngularRate.out_of_range(-1e4).is_some());
        assert!(Rss.out_of_range(-93.0).is_none());
        assert!(Rss.out_of_range(3.0).is_some());
        assert!(Rss.out_of_range(-1e9).is_some());
    }

    #[test]
    fn huge_values_in_a_message_are_shortened() {
        let huge = format!("x must be at most 0.25, got {} (or {})", 1e308, -1e300);
        assert_eq!(
            super::short_numbers(&huge),
            "x must be at most 0.25, got 1e308 (or -1e300)"
        );
        let plain = "loops.max_per_node must be 1 to 100, got 4000000000; line 3.";
        assert_eq!(super::short_numbers(plain), plain);
        let tiny = format!("localize.rotation_step ({}) is too fine", 1e-300);
        assert_eq!(
            super::short_numbers(&tiny),
            "localize.rotation_step (1e-300) is too fine"
        );
        // Digits inside a name stay, and so does a dash that is part of it.
        let names = "start.seed_walks names \"phone_1536574302123456789\" and user-12345678901234567 twice, got é 1e308";
        let big = format!("{names} {}", 1e300);
        let want = format!("{names} 1e300");
        assert_eq!(super::short_numbers(&big), want);
    }
}
