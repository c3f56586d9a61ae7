//! Step counting by normalised auto-correlation of the accelerometer magnitude (Zee, as the paper).
//!
//! For a window start `m` and lag `tau`,
//! `R(m, tau) = sum_{k<tau} (a[m+k] - mu(m,tau)) (a[m+k+tau] - mu(m+tau,tau)) / (tau sigma(m,tau) sigma(m+tau,tau))`.
//! `tau_opt` maximises `R` over one gait cycle, `[0.8 s, 2.0 s]` (the paper's `[40, 100]` samples at 50 Hz,
//! scaled to the real rate), and is then tracked within `+/- 0.2 s`. A window is *idle* when the
//! magnitude's standard deviation is below `idle_std` (a person standing still must not walk), *walking*
//! when `max R > walking_correlation`, and otherwise keeps the previous state. Steps are the peaks of the
//! smoothed magnitude inside walking windows, at least 0.6 step periods apart, where the step period is
//! `tau_opt / 2` when the half lag is positively correlated (`tau_opt` spans two steps) and `tau_opt`
//! otherwise (slow walkers whose single step already fills the search range).
use crate::dataset::AccelSample;
use serde::{Deserialize, Serialize};

/// The step counter's settings (Zee's auto-correlation, with this crate's stop and idle rules).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepCounter {
    /// Shortest gait cycle searched, seconds (paper: 40 samples at 50 Hz).
    pub min_period: f64,
    /// Longest gait cycle searched, seconds (paper: 100 samples at 50 Hz).
    pub max_period: f64,
    /// Once found, `tau_opt` is searched within this many seconds of its last value.
    pub track_window: f64,
    /// `max R` above this starts walking (Zee: 0.7).
    pub walking_correlation: f64,
    /// `max R` below this stops walking (beyond Zee, whose walking state ends only when the phone is
    /// still: a noisy phone in a still hand must not walk either).
    pub stop_correlation: f64,
    /// Magnitude standard deviation below this is standing still, m/s^2 (Zee: 0.01 g).
    pub idle_std: f64,
    /// Evaluation stride, seconds.
    pub hop: f64,
    /// A step's peak must be at least this fraction of the walking bout's median peak prominence.
    pub peak_prominence: f64,
    /// Gaps longer than this split the signal, seconds.
    pub max_gap: f64,
}

impl Default for StepCounter {
    fn default() -> Self {
        StepCounter {
            min_period: 0.8,
            max_period: 2.0,
            track_window: 0.2,
            walking_correlation: 0.7,
            stop_correlation: 0.4,
            idle_std: 0.01 * 9.80665,
            hop: 0.1,
            peak_prominence: 0.4,
            max_gap: 1.0,
        }
    }
}

/// One detected step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Time of the step's peak, s.
    pub t: f64,
    /// Peak-to-trough range of the magnitude over the step, m/s^2 (for Weinberg's step length).
    pub range: f64,
}

/// What the counter found.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepDetection {
    /// The steps found, in time order.
    pub steps: Vec<Step>,
    /// Walking intervals `(start, end)`, seconds.
    pub walking: Vec<(f64, f64)>,
    /// Sampling rate the signal was resampled to, Hz.
    pub rate: f64,
}

/// Prefix sums of `x` and `x^2` for O(1) window means and deviations.
struct Moments {
    s1: Vec<f64>,
    s2: Vec<f64>,
}

impl Moments {
    fn new(x: &[f64]) -> Self {
        let mut s1 = Vec::with_capacity(x.len() + 1);
        let mut s2 = Vec::with_capacity(x.len() + 1);
        let (mut a, mut b) = (0.0, 0.0);
        s1.push(0.0);
        s2.push(0.0);
        for v in x {
            a += v;
            b += v * v;
            s1.push(a);
            s2.push(b);
        }
        Moments { s1, s2 }
    }

    /// Mean and standard deviation of `x[m..m+n]`.
    fn window(&self, m: usize, n: usize) -> (f64, f64) {
        let nf = n as f64;
        let mean = (self.s1[m + n] - self.s1[m]) / nf;
        let var = ((self.s2[m + n] - self.s2[m]) / nf - mean * mean).max(0.0);
        (mean, var.sqrt())
    }
}

/// The normalised auto-correlation `R(m, tau)`.
fn autocorrelation(x: &[f64], mo: &Moments, m: usize, tau: usize) -> f64 {
    let (mu1, s1) = mo.window(m, tau);
    let (mu2, s2) = mo.window(m + tau, tau);
    if s1 <= 1e-12 || s2 <= 1e-12 {
        return 0.0;
    }
    let mut acc = 0.0;
    for k in 0..tau {
        acc += (x[m + k] - mu1) * (x[m + k + tau] - mu2);
    }
    acc / (tau as f64 * s1 * s2)
}

impl StepCounter {
    /// Counts steps in a sorted accelerometer stream.
    pub fn detect(&self, samples: &[AccelSample]) -> StepDetection {
        let rate = estimate_rate(samples);
        let mut out = StepDetection {
            rate,
            ..Default::default()
        };
        if samples.len() < 4 || rate <= 0.0 {
            return out;
        }
        // Split at gaps, resample each piece onto a uniform grid.
        let mut start = 0;
        for k in 1..=samples.len() {
            if k == samples.len() || samples[k].t - samples[k - 1].t > self.max_gap {
                self.detect_segment(&samples[start..k], rate, &mut out);
                start = k;
            }
        }
        out
    }

    fn detect_segment(&self, samples: &[AccelSample], rate: f64, out: &mut StepDetection) {
        let (t0, x) = resample(samples, rate);
        let n = x.len();
        let tau_min = ((self.min_period * rate).round() as usize).max(2);
        let tau_max = ((self.max_period * rate).round() as usize).max(tau_min);
        if n < 2 * tau_min + 1 {
            return;
        }
        let mo = Moments::new(&x);
        let hop = ((self.hop * rate).round() as usize).max(1);
        let track = ((self.track_window * rate).round() as usize).max(1);
        let mut walking = vec![false; n];
        let mut step_period = vec![0usize; n];
        let mut tau_opt: Option<usize> = None;
        let mut is_walking = false;
        let mut m = 0;
        while m + 2 * tau_min <= n {
            let avail = (n - m) / 2;
            let (lo, hi) = match tau_opt {
                Some(t) if is_walking => (
                    t.saturating_sub(track).max(tau_min),
                    (t + track).min(tau_max),
                ),
                _ => (tau_min, tau_max),
            };
            let hi = hi.min(avail);
            if lo > hi {
                break;
            }
            let r: Vec<f64> = (lo..=hi)
                .map(|tau| autocorrelation(&x, &mo, m, tau))
                .collect();
            let (mut best, mut best_tau) = shortest_peak(&r, lo);
            // Tracking can lock onto two gait cycles; fall back to one when it correlates as well.
            let half = best_tau / 2;
            if half >= tau_min && half <= avail {
                let rh = autocorrelation(&x, &mo, m, half);
                if rh >= best - 0.1 {
                    best = rh;
                    best_tau = half;
                }
            }
            let (_, sigma) = mo.window(m, best_tau);
            let confident = sigma >= self.idle_std && best > self.walking_correlation;
            if sigma < self.idle_std || best < self.stop_correlation {
                is_walking = false;
                tau_opt = None;
            } else if confident {
                is_walking = true;
                tau_opt = Some(best_tau);
            }
            if is_walking {
                let period = self.step_period(&x, &mo, m, best_tau, rate);
                // A confident window vouches for all of itself; a held state only for its own stride.
                let end = if confident { m + 2 * best_tau } else { m + hop };
                for k in m..end.min(n) {
                    walking[k] = true;
                    // The shortest period any covering window saw: early windows that straddle the start of
                    // a walk can mistake two steps for one.
                    if step_period[k] == 0 || period < step_period[k] {
                        step_period[k] = period;
                    }
                }
            }
            m += hop;
        }
        // Walking intervals.
        let mut k = 0;
        while k < n {
            if walking[k] {
                let s = k;
                while k < n && walking[k] {
                    k += 1;
                }
                out.walking
                    .push((t0 + s as f64 / rate, t0 + (k - 1) as f64 / rate));
            } else {
                k += 1;
            }
        }
        self.count_peaks(&x, &walking, &step_period, t0, rate, out);
    }

    /// The step period within a gait window: every multiple of the step period correlates, so take the
    /// shortest lag in `[0.3 s, min(tau_opt, 1.2 s)]` that is a local maximum of `R` reaching half the
    /// best correlation there (and at least 0.3); failing that, `tau_opt / 2` when positively correlated
    /// (a gait cycle is two steps), else `tau_opt`.
    fn step_period(&self, x: &[f64], mo: &Moments, m: usize, tau_opt: usize, rate: f64) -> usize {
        let lo = ((0.3 * rate).round() as usize).max(2);
        let hi = ((1.2 * rate).round() as usize)
            .min(tau_opt)
            .min((x.len() - m) / 2);
        if lo + 2 <= hi {
            let r: Vec<f64> = (lo..=hi).map(|l| autocorrelation(x, mo, m, l)).collect();
            let best = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for i in 1..r.len() - 1 {
                if r[i] >= r[i - 1] && r[i] >= r[i + 1] && r[i] >= (0.5 * best).max(0.3) {
                    return lo + i;
                }
            }
        }
        let half = tau_opt / 2;
        if half >= 2 && autocorrelation(x, mo, m, half) > 0.0 {
            half
        } else {
            tau_opt
        }
    }

    /// Peaks of the lightly smoothed magnitude inside walking windows: local maxima over half a step
    /// period on each side, at least 0.6 periods apart, whose prominence (rise above the lowest value
    /// within half a period on both sides) is at least `peak_prominence` of the bout's median prominence.
    fn count_peaks(
        &self,
        x: &[f64],
        walking: &[bool],
        period: &[usize],
        t0: f64,
        rate: f64,
        out: &mut StepDetection,
    ) {
        let n = x.len();
        // A centred moving average over ~0.1 s removes sample noise without moving the peaks.
        let w = ((0.05 * rate).round() as usize).max(1);
        let mo = Moments::new(x);
        let smooth: Vec<f64> = (0..n)
            .map(|k| {
                let a = k.saturating_sub(w);
                let b = (k + w + 1).min(n);
                mo.window(a, b - a).0
            })
            .collect();
        let mut k = 0;
        while k < n {
            if !walking[k] {
                k += 1;
                continue;
            }
            let start = k;
            while k < n && walking[k] {
                k += 1;
            }
            // Candidates in this walking bout: (index, prominence, trough before).
            let mut cand: Vec<(usize, f64, f64)> = Vec::new();
            for j in start.max(1)..k.min(n - 1) {
                let p = period[j].max(2);
                let half = (p / 2).max(1);
                let a = j.saturating_sub(half);
                let b = (j + half + 1).min(n);
                if (a..b).any(|i| smooth[i] > smooth[j] || (smooth[i] == smooth[j] && i < j)) {
                    continue;
                }
                let left = smooth[a..=j].iter().copied().fold(f64::INFINITY, f64::min);
                let right = smooth[j..b].iter().copied().fold(f64::INFINITY, f64::min);
                cand.push((j, (smooth[j] - left).min(smooth[j] - right), left));
            }
            if cand.is_empty() {
                continue;
            }
            let mut prom: Vec<f64> = cand.iter().map(|c| c.1).collect();
            prom.sort_by(f64::total_cmp);
            let threshold = self.peak_prominence * prom[prom.len() / 2];
            let mut last: Option<usize> = None;
            for (j, pr, trough) in cand {
                if pr < threshold || pr <= 0.0 {
                    continue;
                }
                if last.is_some_and(|l| ((j - l) as f64) < 0.6 * period[j].max(2) as f64) {
                    continue;
                }
                out.steps.push(Step {
                    t: t0 + j as f64 / rate,
                    range: smooth[j] - trough,
                });
                last = Some(j);
            }
        }
    }
}

/// The lag to use: multiples of the gait cycle correlate almost as well as the cycle itself, so take the
/// shortest local maximum within 0.1 of the best correlation. Returns `(R, tau)`.
fn shortest_peak(r: &[f64], lo: usize) -> (f64, usize) {
    let best = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for (i, &v) in r.iter().enumerate() {
        let left = i == 0 || r[i - 1] <= v;
        let right = i + 1 == r.len() || r[i + 1] <= v;
        if left && right && v >= best - 0.1 {
            return (v, lo + i);
        }
    }
    (best, lo)
}

/// Median sampling rate of a stream, Hz.
pub fn estimate_rate(samples: &[AccelSample]) -> f64 {
    let mut dt: Vec<f64> = samples
        .windows(2)
        .map(|w| w[1].t - w[0].t)
        .filter(|d| *d > 0.0)
        .collect();
    if dt.is_empty() {
        return 0.0;
    }
    dt.sort_by(f64::total_cmp);
    1.0 / dt[dt.len() / 2]
}

/// Linear resampling of the magnitude onto `t0 + k / rate`.
fn resample(samples: &[AccelSample], rate: f64) -> (f64, Vec<f64>) {
    let t0 = samples[0].t;
    let t1 = samples[samples.len() - 1].t;
    let n = ((t1 - t0) * rate).floor() as usize + 1;
    let mut out = Vec::with_capacity(n);
    let mut j = 0;
    for k in 0..n {
        let t = t0 + k as f64 / rate;
        while j + 1 < samples.len() && samples[j + 1].t < t {
            j += 1;
        }
        let a = &samples[j];
        let v = if j + 1 < samples.len() {
            let b = &samples[j + 1];
            let span = b.t - a.t;
            let f = if span > 0.0 {
                ((t - a.t) / span).clamp(0.0, 1.0)
            } else {
                0.0
            };
            a.magnitude() + f * (b.magnitude() - a.magnitude())
        } else {
            a.magnitude()
        };
        out.push(v);
    }
    (t0, out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A walking signal: `(duration s, cadence steps/s)` segments, cadence 0 for standing still; returns
    /// the samples and the true number of steps.
    pub(crate) fn synthetic(
        segments: &[(f64, f64)],
        rate: f64,
        noise: f64,
        seed: u64,
    ) -> (Vec<AccelSample>, usize) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = Normal::new(0.0, noise).unwrap();
        let jitter = Normal::new(0.0, 0.1 / rate).unwrap();
        let mut out = Vec::new();
        let mut t = 0.0;
        let mut steps = 0;
        for &(dur, cadence) in segments {
            let samples = (dur * rate).round() as usize;
            for k in 0..samples {
                let local = k as f64 / rate;
                let phase = local * cadence;
                // Magnitude: gravity plus a step bump and a weaker gait-cycle (left/right) component.
                let m = if cadence > 0.0 {
                    9.81 + 2.5
                        * (2.0 * std::f64::consts::PI * phase - std::f64::consts::FRAC_PI_2)
                            .sin()
                            .max(-1.0)
                        + 0.6 * (std::f64::consts::PI * phase).sin()
                } else {
                    9.81
                };
                let ts = t + local + jitter.sample(&mut rng);
                out.push(AccelSample {
                    t: ts,
                    a: [
                        0.3 * n.sample(&mut rng),
                        0.3 * n.sample(&mut rng),
                        m + n.sample(&mut rng),
                    ],
                });
            }
            if cadence > 0.0 {
                steps += (dur * cadence).round() as usize;
            }
            t += dur;
        }
        out.sort_by(|a, b| a.t.total_cmp(&b.t));
        (out, steps)
    }

    #[test]
    fn counts_exact_steps_with_noise_pauses_and_cadence_changes() {
        let counter = StepCounter::default();
        let cases: &[(&[(f64, f64)], f64)] = &[
            (&[(2.0, 0.0), (20.0, 2.0), (3.0, 0.0)], 0.3),
            (
                &[
                    (1.5, 0.0),
                    (15.0, 1.6),
                    (5.0, 0.0),
                    (12.0, 2.25),
                    (2.0, 0.0),
                ],
                0.4,
            ),
            (&[(2.0, 0.0), (10.0, 1.8), (10.0, 2.2), (2.0, 0.0)], 0.3),
            (&[(2.0, 0.0), (20.0, 1.2), (2.0, 0.0)], 0.2),
        ];
        for (i, (segments, noise)) in cases.iter().enumerate() {
            let (samples, truth) = synthetic(segments, 50.0, *noise, i as u64);
            let d = counter.detect(&samples);
            assert_eq!(
                d.steps.len(),
                truth,
                "case {i}: {} steps counted, {truth} true",
                d.steps.len()
            );
        }
    }

    #[test]
    fn standing_still_does_not_walk() {
        let (samples, truth) = synthetic(&[(30.0, 0.0)], 50.0, 0.05, 9);
        assert_eq!(truth, 0);
        let d = StepCounter::default().detect(&samples);
        assert_eq!(d.steps.len(), 0);
        assert!(d.walking.is_empty());
    }

    #[test]
    fn scales_with_the_sampling_rate() {
        let (samples, truth) = synthetic(&[(2.0, 0.0), (16.0, 2.0), (2.0, 0.0)], 100.0, 0.3, 4);
        let d = StepCounter::default().detect(&samples);
        assert!((d.rate - 100.0).abs() < 2.0, "{}", d.rate);
        assert_eq!(d.steps.len(), truth);
    }
}
