//! The simulation's settings (`SimConfig`): every field is a key of `rfslam simulate --config SIM.toml`,
//! and two named presets: `paper` (the default) and `real` (a radio as hard as real phone WiFi).
use serde::{Deserialize, Serialize};

/// A named set of settings: `preset = "paper"` or `"real"` in a simulation config, `rfslam simulate
/// --preset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// Calibrated to the paper's building (`SimConfig::paper`, the default).
    Paper,
    /// Its radio calibrated to the real ILC floors (`SimConfig::real`).
    Real,
}

impl Preset {
    /// The preset's settings.
    pub fn config(self) -> SimConfig {
        match self {
            Preset::Paper => SimConfig::paper(),
            Preset::Real => SimConfig::real(),
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(Preset::Paper),
            "real" => Ok(Preset::Real),
            other => Err(format!("unknown preset {other:?} (paper or real)")),
        }
    }
}

/// The defaults (the `paper` preset) are calibrated so that rfslam's own measurements match the paper's:
/// APs per scan by RSS threshold and the raw odometry error of both kinds (`docs/SIMULATOR.md`, checked
/// by the simulator test).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Seed of every random stream: the same seed and settings give the same data.
    pub seed: u64,
    /// Number of users (walks).
    pub users: usize,
    /// Walking time per user, seconds.
    pub duration: f64,
    /// Floor size along x, m, with corridors every `corridor_spacing` along both axes.
    pub width: f64,
    /// Floor size along y, m.
    pub height: f64,
    /// Distance between corridors along x and along y, m.
    pub corridor_spacing: [f64; 2],
    /// Number of access points (each broadcasting `bssids_per_ap` BSSIDs).
    pub access_points: usize,
    /// RSS at 1 m, dBm.
    pub tx_power: f64,
    /// The path-loss exponent: RSS falls by 10 times this dB per decade of distance.
    pub path_loss_exponent: f64,
    /// Spatially correlated shadowing: its standard deviation, dB.
    pub shadowing_db: f64,
    /// Correlation length of the shadowing, m.
    pub shadowing_length: f64,
    /// Per-scan fading, dB.
    pub fading_db: f64,
    /// Readings below this are never reported, dBm.
    pub detection_floor: f64,
    /// Over this many dB above the floor the chance of hearing an AP falls linearly to zero (phones lose
    /// weak APs well before the floor).
    pub detection_ramp_db: f64,
    /// Chance that a reading that would be heard is missed anyway.
    pub miss_probability: f64,
    /// Time between WiFi scans, s.
    pub scan_interval: f64,
    /// Walking speed, m/s.
    pub speed: f64,
    /// Probability per second of starting a pause (3-8 s).
    pub pause_rate: f64,
    /// Tango-like odometry: standard deviation of the per-user scale error, a fraction.
    pub tango_scale_sigma: f64,
    /// Tango-like heading drift, rad per sqrt(s).
    pub tango_heading_drift: f64,
    /// Step-counter data: mean step length, m.
    pub step_length: f64,
    /// Standard deviation of each step's length about the mean, m.
    pub step_length_sigma: f64,
    /// Compass: standard deviation of the per-user bias, rad.
    pub compass_bias_sigma: f64,
    /// Amplitude of the local magnetic disturbance, rad.
    pub compass_disturbance: f64,
    /// Seconds between Tango-like poses, rounded to whole scan intervals (the paper's Tango logged every
    /// 5 s; rfslam interpolates the poses at the scans).
    pub tango_interval: f64,
    /// Phones acting as WiFi hotspots, carried along walks of their own: a BSSID heard in different
    /// places at different times. Drawn from their own random stream, so the rest of the data is the same
    /// with or without them.
    pub mobile_hotspots: usize,
    /// RSS of a hotspot at 1 m, dBm.
    pub hotspot_tx_power: f64,
    /// Attenuation per wall crossed between an AP and the phone, dB (0: no walls, their loss to be folded
    /// into the path-loss exponent). With walls the floor plan is written out.
    pub wall_loss_db: f64,
    /// Corridor width, m: rooms between corridors are walled this far from the corridor lines.
    pub corridor_width: f64,
    /// Each user starts at a random intersection instead of the paper's common start (crowdsourced
    /// walks; rfslam's `unknown` start protocol).
    pub start_anywhere: bool,
    /// Each user's Tango-like frame but the first starts in a random yaw, as a VIO session does (drawn
    /// after the odometry's own errors, so the rest of the data is the same; rfslam's `[frames]`).
    pub tango_frames_turned: bool,
    /// Height of the access points above the phone, m: the distance to an AP counts it (0: in the
    /// phone's plane, at least 1 m away).
    pub ap_height: f64,
    /// BSSIDs each access point broadcasts (virtual APs, one per SSID or band): they share its place,
    /// shadowing and walls, and each fades and is detected on its own. 1: one each.
    pub bssids_per_ap: usize,
    /// A scan reads each AP this long before its time stamp, s: between the two bounds, fixed per AP
    /// (its channel's place in the sweep). [0, 0]: where the scan is stamped.
    pub scan_lag: [f64; 2],
    /// Android's scan cache: every scan also re-reports each BSSID heard within this many seconds and not
    /// heard now, at the RSS it was last heard with, s. 0: no cache.
    pub cache_seconds: f64,
    /// Write the cache's re-reports into the scans. rfslam's format has no `last_seen`, so they cannot be
    /// told apart there: the scans are then what `rfslam convert --keep-cached` leaves of a real floor.
    /// Off, they are what rfslam's ILC reader leaves of a real phone's log: the readings heard.
    pub keep_cached: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            seed: 1,
            users: 4,
            duration: 600.0,
            width: 130.0,
            height: 70.0,
            corridor_spacing: [26.0, 17.5],
            access_points: 1702,
            tx_power: -28.0,
            path_loss_exponent: 3.5,
            shadowing_db: 5.0,
            shadowing_length: 8.0,
            fading_db: 3.0,
            detection_floor: -95.0,
            detection_ramp_db: 15.0,
            miss_probability: 0.1,
            scan_interval: 1.0,
            speed: 1.2,
            pause_rate: 0.01,
            tango_scale_sigma: 0.028,
            tango_heading_drift: 0.011,
            step_length: 0.7,
            step_length_sigma: 0.05,
            compass_bias_sigma: 0.21,
            compass_disturbance: 0.32,
            tango_interval: 5.0,
            mobile_hotspots: 5,
            hotspot_tx_power: -30.0,
            wall_loss_db: 8.0,
            corridor_width: 3.0,
            start_anywhere: false,
            tango_frames_turned: false,
            ap_height: 0.0,
            bssids_per_ap: 1,
            scan_lag: [0.0, 0.0],
            cache_seconds: 0.0,
            keep_cached: false,
        }
    }
}

/// Whether a line of a simulation config sets the preset.
fn is_preset_line(line: &str) -> bool {
    line.trim_start()
        .strip_prefix("preset")
        .is_some_and(|rest| rest.trim_start().starts_with('='))
}

impl SimConfig {
    /// The paper's building and noise (the default; `docs/SIMULATOR.md`, "Calibration").
    pub fn paper() -> Self {
        SimConfig::default()
    }

    /// The paper's building, walkers and motion with a radio calibrated to the real ILC floors' WiFi
    /// (`docs/SIMULATOR.md`, "As hard as real WiFi", says where each value comes from).
    pub fn real() -> Self {
        SimConfig {
            // Measured on the real floors (each value's measurement in docs/SIMULATOR.md).
            scan_interval: 2.0,
            detection_floor: -93.0,
            detection_ramp_db: 8.0,
            miss_probability: 0.2,
            fading_db: 3.5,
            scan_lag: [0.5, 1.9],
            cache_seconds: 30.0,
            bssids_per_ap: 3,
            // Chosen to match the real floors' APs per scan, RSS spread and similarity against distance.
            access_points: 220,
            ap_height: 5.0,
            tx_power: -20.0,
            wall_loss_db: 4.0,
            shadowing_length: 20.0,
            ..SimConfig::paper()
        }
    }

    /// Reads a simulation config (TOML, the fields of `SimConfig` and optionally `preset = "paper"` or
    /// `"real"`; missing fields keep the preset's values, the paper's by default).
    pub fn load(path: &std::path::Path) -> crate::Result<SimConfig> {
        Self::load_over(path, None)
    }

    /// As `load`, with `preset` (when given) in place of the file's own.
    pub fn load_over(path: &std::path::Path, preset: Option<Preset>) -> crate::Result<SimConfig> {
        let text = crate::error::read_text(path)?;
        let c = Self::from_text(&text, path, preset)?;
        c.validate().map_err(|m| {
            let line = crate::io::toml_file::key_line(&text, &m);
            crate::Error::parse(path, line, crate::dataset::limits::short_numbers(&m))
        })?;
        Ok(c)
    }

    fn from_text(
        text: &str,
        path: &std::path::Path,
        preset: Option<Preset>,
    ) -> crate::Result<SimConfig> {
        let table: toml::Table = crate::io::toml_file::from_toml(text, path)?;
        let mut named = None;
        let mut body = std::borrow::Cow::Borrowed(text);
        if let Some(v) = table.get("preset") {
            let line = text.lines().position(is_preset_line).map_or(0, |i| i + 1);
            let p = v
                .as_str()
                .ok_or_else(|| "preset must be a string: \"paper\" or \"real\"".to_string())
                .and_then(str::parse::<Preset>)
                .map_err(|m| crate::Error::parse(path, line, m))?;
            named = Some(p);
            // The rest of the file is read as it stands, so an error names its own line.
            body = text
                .lines()
                .map(|l| if is_preset_line(l) { "" } else { l })
                .collect::<Vec<_>>()
                .join("\n")
                .into();
        }
        // The keys, their types and values checked, on the paper's defaults.
        let keys: SimConfig = crate::io::toml_file::from_toml(&body, path)?;
        let base = preset.or(named).unwrap_or(Preset::Paper);
        if base == Preset::Paper {
            return Ok(keys);
        }
        // The keys the file sets, laid over the preset.
        let as_table = |c: &SimConfig| match toml::Value::try_from(c) {
            Ok(toml::Value::Table(t)) => t,
            _ => unreachable!("a simulation config serialises to a table"),
        };
        let (mut merged, set) = (as_table(&base.config()), as_table(&keys));
        for k in table.keys().filter(|k| *k != "preset") {
            if let Some(v) = set.get(k) {
                merged.insert(k.clone(), v.clone());
            }
        }
        toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| crate::Error::parse(path, 0, e.message().to_string()))
    }

    /// The config as TOML, as written beside a simulated dataset (`simulation.toml`).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("simulation config serialises")
    }

    /// Values that make no sense are errors before anything is simulated.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("duration", self.duration),
            ("width", self.width),
            ("height", self.height),
            ("corridor_spacing[0]", self.corridor_spacing[0]),
            ("corridor_spacing[1]", self.corridor_spacing[1]),
            ("shadowing_length", self.shadowing_length),
            ("scan_interval", self.scan_interval),
            ("speed", self.speed),
            ("step_length", self.step_length),
            ("tango_interval", self.tango_interval),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be positive, got {v}"));
            }
        }
        // The physical ranges, with room to spare (NaN and infinity fall outside them). Beyond these the
        // simulated phone writes values no reader takes (NaN accelerations, walls at 1e307 m) or a
        // building nobody walks.
        let pi = std::f64::consts::PI;
        for (name, v, lo, hi, unit) in [
            ("width", self.width, 1.0, 1e4, " m"),
            ("height", self.height, 1.0, 1e4, " m"),
            ("speed", self.speed, 0.0, 10.0, " m/s"),
            ("step_length", self.step_length, 0.0, 3.0, " m"),
            ("step_length_sigma", self.step_length_sigma, 0.0, 1.0, " m"),
            ("tango_scale_sigma", self.tango_scale_sigma, 0.0, 1.0, ""),
            (
                "tango_heading_drift",
                self.tango_heading_drift,
                0.0,
                1.0,
                " rad/sqrt(s)",
            ),
            (
                "compass_bias_sigma",
                self.compass_bias_sigma,
                0.0,
                pi,
                " rad",
            ),
            (
                "compass_disturbance",
                self.compass_disturbance,
                0.0,
                pi,
                " rad",
            ),
            ("pause_rate", self.pause_rate, 0.0, 1.0, " per s"),
            ("tx_power", self.tx_power, -100.0, 50.0, " dBm"),
            (
                "hotspot_tx_power",
                self.hotspot_tx_power,
                -100.0,
                50.0,
                " dBm",
            ),
            ("detection_floor", self.detection_floor, -200.0, 0.0, " dBm"),
            ("path_loss_exponent", self.path_loss_exponent, 0.0, 10.0, ""),
            ("shadowing_db", self.shadowing_db, 0.0, 50.0, " dB"),
            ("fading_db", self.fading_db, 0.0, 50.0, " dB"),
            (
                "detection_ramp_db",
                self.detection_ramp_db,
                0.0,
                100.0,
                " dB",
            ),
            ("wall_loss_db", self.wall_loss_db, 0.0, 200.0, " dB"),
            ("shadowing_length", self.shadowing_length, 0.0, 1e4, " m"),
            ("corridor_width", self.corridor_width, 0.0, 100.0, " m"),
            ("ap_height", self.ap_height, 0.0, 1000.0, " m"),
            ("scan_lag[0]", self.scan_lag[0], 0.0, 60.0, " s"),
            ("scan_lag[1]", self.scan_lag[1], 0.0, 60.0, " s"),
            ("cache_seconds", self.cache_seconds, 0.0, 3600.0, " s"),
        ] {
            if !(lo..=hi).contains(&v) {
                // Those checked positive above open at 0.
                let open = if lo == 0.0 && positive.iter().any(|(k, _)| *k == name) {
                    "("
                } else {
                    "["
                };
                return Err(format!(
                    "{name} must lie in {open}{lo}, {hi}]{unit}, got {v}"
                ));
            }
        }
        if self.scan_lag[0] > self.scan_lag[1] {
            return Err(format!(
                "scan_lag must be [earliest, latest] with earliest <= latest, got {:?}",
                self.scan_lag
            ));
        }
        if self.users == 0 {
            return Err("users must be at least 1".into());
        }
        if !(0.0..1.0).contains(&self.miss_probability) {
            return Err(format!(
                "miss_probability must lie in [0, 1), got {}",
                self.miss_probability
            ));
        }
        // Sizes beyond what anyone can write or read (the 100-user crowd of the README, 1e5 scans, is
        // 1.1 GB) are refused up front instead of running for days.
        let scans = self.users as f64 * self.duration / self.scan_interval;
        if scans > 1e7 {
            return Err(format!(
                "{} users x {} s at one scan per {} s is {scans:.3e} scans (~{:.0} GB of logs); at most 1e7",
                self.users,
                self.duration,
                self.scan_interval,
                scans * 1.1e-5
            ));
        }
        if self.bssids_per_ap == 0 || self.bssids_per_ap > 256 {
            return Err(format!(
                "bssids_per_ap must lie between 1 and 256, got {}",
                self.bssids_per_ap
            ));
        }
        let bssids = self.access_points.saturating_mul(self.bssids_per_ap);
        if bssids.saturating_add(self.mobile_hotspots) > 1_000_000 {
            return Err(format!(
                "access_points x bssids_per_ap + mobile_hotspots must be at most 1e6, got {}",
                bssids.saturating_add(self.mobile_hotspots)
            ));
        }
        let corridors = [0, 1].map(|k| [self.width, self.height][k] / self.corridor_spacing[k]);
        if corridors.iter().any(|&c| c > 10_000.0) {
            return Err(format!(
                "the floor would have {:.0} x {:.0} corridors (width / corridor_spacing[0], height / \
                 corridor_spacing[1]); at most 10000 each way",
                corridors[0], corridors[1]
            ));
        }
        // The 50 Hz ground truth is sampled at the scan and Tango intervals.
        for (name, v) in [
            ("scan_interval", self.scan_interval),
            ("tango_interval", self.tango_interval),
        ] {
            if v < 0.02 || v > self.duration {
                return Err(format!(
                    "{name} must lie between 0.02 s and the duration ({} s), got {v}",
                    self.duration
                ));
            }
        }
        Ok(())
    }
}
