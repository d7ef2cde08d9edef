//! Simulation settings and presets. Every field can be overridden from a TOML file or
//! `--set key=value` on the command line; a seed makes a mission deterministic.

use serde::{Deserialize, Serialize};

fn default_speed_wavelengths() -> [f64; 2] {
    [1500.0, 6000.0]
}

/// GPS shift truth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShiftTruth {
    None,
    /// One shift for the whole block (`shift_m`).
    Block,
    /// One random shift per strip (σ `shift_sigma_m`), plus `shift_m`.
    Strip,
}

/// A second camera triggered with the first: its own mount and time offset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera2 {
    pub boresight_deg: [f64; 3],
    pub lever_arm_m: [f64; 3],
    pub dt_ms: f64,
}

/// All settings of a simulated mission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    pub name: String,
    pub seed: u64,
    // Block origin (ground level) and time.
    pub origin_lat_deg: f64,
    pub origin_lon_deg: f64,
    pub origin_h_m: f64,
    pub gps_week: i64,
    pub start_sow_s: f64,
    /// Trajectory log rate (Hz).
    pub rate_hz: f64,
    // Camera.
    pub scale: f64,
    pub c_mm: f64,
    pub format_mm: f64,
    pub pixel_mm: f64,
    /// Radial distortion x_d = x (1 + k1 r² + k2 r⁴), r in mm (0: none).
    pub k1_per_mm2: f64,
    pub k2_per_mm4: f64,
    // Flight plan.
    pub forward_overlap: f64,
    pub side_overlap: f64,
    pub strips: usize,
    pub images_per_strip: usize,
    /// Images of each cross strip (their number is the number of cross strips).
    pub cross_images: Vec<usize>,
    /// Course of the first strip (deg, clockwise from north).
    pub strip_course_deg: f64,
    pub speed_mps: f64,
    /// Relative amplitude of a slow (9 km) along-track speed variation.
    pub speed_variation: f64,
    /// Along-track speed variation as flown (gusts, throttle): its rms (m/s), a sum of
    /// sinusoids of random phase with wavelengths spread log-uniformly over
    /// `speed_wavelengths_m` (0: constant speed).
    #[serde(default)]
    pub speed_rms_mps: f64,
    #[serde(default = "default_speed_wavelengths")]
    pub speed_wavelengths_m: [f64; 2],
    /// Speed change while taking the first and last image of each strip (m/s; paper test E).
    pub end_speed_change_mps: f64,
    pub bank_deg: f64,
    pub run_in_m: f64,
    /// Wind (east, north) in m/s: gives the crab angle.
    pub wind_mps: [f64; 2],
    pub pitch_deg: f64,
    /// Amplitude of attitude wander (deg).
    pub wander_deg: f64,
    // Ground.
    pub terrain_amplitude_m: f64,
    pub tie_spacing_m: f64,
    pub gcps: usize,
    pub check_points: usize,
    // System calibration truth.
    /// True exposure = recorded time tag + Δt.
    pub dt_ms: f64,
    /// Boresight Υ (deg): R_c^b = R1 R2 R3.
    pub boresight_deg: [f64; 3],
    /// Lever arm A^c from the projection centre to the navigation reference point (m, camera frame).
    pub lever_arm_m: [f64; 3],
    pub nodal_m: f64,
    pub shift: ShiftTruth,
    pub shift_m: [f64; 3],
    pub shift_sigma_m: f64,
    /// Linear drift of the shift within each strip (m/s, each axis).
    pub shift_drift_mps: [f64; 3],
    // Noise (1 σ).
    pub sigma_image_mm: f64,
    pub sigma_gcp_m: [f64; 3],
    /// Survey σ of the check points' known coordinates (m).
    pub sigma_check_m: [f64; 3],
    pub sigma_position_m: [f64; 3],
    /// Heading, pitch, roll.
    pub sigma_attitude_mdeg: [f64; 3],
    pub sigma_velocity_mps: [f64; 3],
    pub sigma_gyro_radps: f64,
    /// σ of the external-AT exterior orientations written to `eo_observations.csv`.
    pub sigma_eo_m: [f64; 3],
    pub sigma_eo_mdeg: [f64; 3],
    /// Correlation time (s) of the INS/GPS position, attitude and velocity errors: a
    /// first-order Gauss–Markov process sampled at the exposures (0: independent).
    pub nav_error_correlation_s: f64,
    /// A second camera (same interior orientation), none by default.
    pub camera2: Option<Camera2>,
    /// No noise at all (truth recovery tests).
    pub noise_free: bool,
    // Perturbations.
    /// A position jump over the second half of a strip (GPS cycle slip), m (E, N, U).
    pub slip_m: [f64; 3],
    /// The strip of the slip (default: the central strip).
    pub slip_strip: Option<usize>,
    pub blunders: usize,
    pub blunder_mm: f64,
    // The exposure events as a logger records them (`syncal sync`).
    /// The offset of the clock that tags the events from GPS time (s, any size): every tag in
    /// events.csv is the recorded epoch + this; the log stays on GPS time.
    pub clock_offset_s: f64,
    /// Images whose trigger the logger missed (no event; seeded, never the first or last).
    pub missed_triggers: usize,
    /// Events with no image (seeded, between two exposures).
    pub extra_events: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig::pavia()
    }
}

impl SimConfig {
    /// The paper's table 2 configuration with the table 4 precisions.
    pub fn pavia() -> Self {
        SimConfig {
            name: "pavia".into(),
            seed: 1,
            origin_lat_deg: 45.19,
            origin_lon_deg: 9.16,
            origin_h_m: 120.0,
            gps_week: 1400,
            start_sow_s: 300_000.0,
            rate_hz: 200.0,
            scale: 8000.0,
            c_mm: 150.0,
            format_mm: 230.0,
            pixel_mm: 0.012,
            k1_per_mm2: 0.0,
            k2_per_mm4: 0.0,
            forward_overlap: 0.6,
            side_overlap: 0.6,
            strips: 7,
            images_per_strip: 11,
            cross_images: vec![14, 13, 14, 13],
            strip_course_deg: 90.0,
            speed_mps: 70.0,
            speed_variation: 0.0,
            speed_rms_mps: 1.5,
            speed_wavelengths_m: default_speed_wavelengths(),
            end_speed_change_mps: 0.0,
            bank_deg: 25.0,
            run_in_m: 800.0,
            wind_mps: [4.0, -3.0],
            pitch_deg: 2.0,
            wander_deg: 0.3,
            terrain_amplitude_m: 15.0,
            tie_spacing_m: 300.0,
            gcps: 8,
            check_points: 24,
            dt_ms: 10.0,
            boresight_deg: [0.05, -0.03, 0.1],
            lever_arm_m: [0.1, -0.05, 1.2],
            nodal_m: 0.0,
            shift: ShiftTruth::Block,
            shift_m: [0.12, -0.08, 0.15],
            shift_sigma_m: 0.0,
            shift_drift_mps: [0.0; 3],
            sigma_image_mm: 0.005,
            sigma_gcp_m: [0.05, 0.05, 0.07],
            sigma_check_m: [0.01, 0.01, 0.015],
            sigma_position_m: [0.05, 0.05, 0.07],
            sigma_attitude_mdeg: [8.0, 5.0, 5.0],
            sigma_velocity_mps: [0.005, 0.005, 0.005],
            sigma_gyro_radps: 0.0,
            sigma_eo_m: [0.03, 0.03, 0.03],
            sigma_eo_mdeg: [2.0, 2.0, 2.0],
            nav_error_correlation_s: 0.0,
            camera2: None,
            noise_free: false,
            slip_m: [0.0; 3],
            slip_strip: None,
            blunders: 0,
            blunder_mm: 0.05,
            clock_offset_s: 0.0,
            missed_triggers: 0,
            extra_events: 0,
        }
    }

    /// A preset by name: `pavia`, `pavia-nonconst` (test E: strip ends at another speed),
    /// `pavia-slip` (50 cm jump on half a central strip, Δt = 0).
    pub fn preset(name: &str) -> Option<Self> {
        let mut c = SimConfig::pavia();
        match name {
            "pavia" => {}
            "pavia-nonconst" => {
                c.name = name.into();
                c.end_speed_change_mps = 15.0;
            }
            "pavia-slip" => {
                // Paper section 3.2: no time perturbation, a 50 cm jump on half a central strip.
                c.name = name.into();
                c.slip_m = [0.5, 0.5, 0.5];
                c.dt_ms = 0.0;
            }
            "large" => {
                // Issue 14's timing block: 100 × 100 images at 60 % × 60 %, no cross strips,
                // 256 GCPs and 225 check points, a 2 Hz log (enough for first-order control);
                // `--set strips=… --set images_per_strip=…` scales it.
                c.name = name.into();
                c.strips = 100;
                c.images_per_strip = 100;
                c.forward_overlap = 0.6;
                c.side_overlap = 0.6;
                c.cross_images = Vec::new();
                c.gcps = 256;
                c.check_points = 225;
                c.rate_hz = 2.0;
                // ≈ 300 image observations per image, as the blocks of issue 14.
                c.tie_spacing_m /= 2.8;
            }
            _ => return None,
        }
        Some(c)
    }

    /// Ground distance between exposures (m).
    pub fn base_m(&self) -> f64 {
        (1.0 - self.forward_overlap) * self.format_mm * 1e-3 * self.scale
    }

    /// Distance between strips (m).
    pub fn strip_spacing_m(&self) -> f64 {
        (1.0 - self.side_overlap) * self.format_mm * 1e-3 * self.scale
    }

    /// Flying height above ground (m).
    pub fn flying_height_m(&self) -> f64 {
        self.c_mm * 1e-3 * self.scale
    }

    /// Checks the settings; an error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f64, name: &str| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(format!("{name} must be positive"))
            }
        };
        pos(self.rate_hz, "rate_hz")?;
        pos(self.scale, "scale")?;
        pos(self.c_mm, "c_mm")?;
        pos(self.format_mm, "format_mm")?;
        pos(self.speed_mps, "speed_mps")?;
        pos(self.tie_spacing_m, "tie_spacing_m")?;
        if !(0.0..0.95).contains(&self.forward_overlap) || !(0.0..0.95).contains(&self.side_overlap)
        {
            return Err("forward_overlap and side_overlap must be in [0, 0.95)".into());
        }
        if !(5.0..=45.0).contains(&self.bank_deg) {
            return Err("bank_deg must be in [5, 45]".into());
        }
        if self.strips == 0 || self.images_per_strip < 3 {
            return Err("at least one strip of 3 images".into());
        }
        if self.cross_images.iter().any(|&n| n < 3) {
            return Err("cross strips need at least 3 images".into());
        }
        if self.end_speed_change_mps.abs() >= 0.5 * self.speed_mps {
            return Err("end_speed_change_mps must be below half the speed".into());
        }
        if !(self.speed_rms_mps >= 0.0 && 4.0 * self.speed_rms_mps < self.speed_mps) {
            return Err("speed_rms_mps must be in [0, speed_mps / 4)".into());
        }
        let [a, b] = self.speed_wavelengths_m;
        if !(a > 0.0 && b >= a && b.is_finite()) {
            return Err("speed_wavelengths_m must be [shortest, longest] > 0".into());
        }
        if !self.clock_offset_s.is_finite() || self.clock_offset_s.abs() > 1e6 {
            return Err("clock_offset_s must be finite and within ±1e6 s".into());
        }
        let images = self.strips * self.images_per_strip + self.cross_images.iter().sum::<usize>();
        if self.missed_triggers + 2 > images {
            return Err(format!(
                "missed_triggers {} leaves fewer than 2 of the {images} images",
                self.missed_triggers
            ));
        }
        if self.extra_events > 10 * images {
            return Err(format!(
                "extra_events {} is more than 10 per image",
                self.extra_events
            ));
        }
        if let Some(s) = self.slip_strip {
            if s >= self.strips + self.cross_images.len() {
                return Err(format!("slip_strip {s} does not exist"));
            }
        }
        Ok(())
    }
}
