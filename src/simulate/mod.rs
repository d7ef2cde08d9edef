//! Missions with known truth (`syncal simulate`): flight, camera, ground, errors, and the
//! files a user would feed the product, so that every claim about Δt, shifts and
//! boresight can be checked against a truth.
//!
//! - [`config`]: settings and presets (`pavia`, `pavia-nonconst`, `pavia-slip`).
//! - [`flight`]: strips, Dubins turns, speed profile, attitudes and gyro rates.
//! - [`mission`]: exposures, ground points, image measurements, the logged trajectory.
//! - [`events`]: the exposure events as a logger records them (clock offset, missed
//!   triggers, extra events).
//! - [`write`]: the project, logs (CSV, SBET, ROS 2 MCAP), events, exposure table, truth.json.

pub mod config;
pub mod events;
pub mod flight;
pub mod mission;
pub mod rng;
pub mod write;

pub use config::SimConfig;
pub use mission::Mission;
pub use write::{write_project, write_project_with, LogFormats, Written};

/// Applies TOML overrides (a file's table, then `key=value` items) to a configuration.
/// Settings that are absent (None) by default and so missing from the serialised table.
const OPTIONAL_SETTINGS: [&str; 2] = ["slip_strip", "camera2"];

pub fn apply_overrides(
    cfg: &SimConfig,
    file_text: Option<&str>,
    items: &[String],
) -> Result<SimConfig, String> {
    let mut value = toml::Value::try_from(cfg).map_err(|e| e.to_string())?;
    let table = value
        .as_table_mut()
        .ok_or("internal: configuration is not a table")?;
    if let Some(text) = file_text {
        let over: toml::Table =
            toml::from_str(text).map_err(|e| format!("configuration file: {}", e.message()))?;
        for (k, v) in over {
            if !table.contains_key(&k) && !OPTIONAL_SETTINGS.contains(&k.as_str()) {
                return Err(format!("unknown setting '{k}'"));
            }
            table.insert(k, v);
        }
    }
    for item in items {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| format!("--set '{item}' is not key=value"))?;
        let k = k.trim();
        if !table.contains_key(k) && !OPTIONAL_SETTINGS.contains(&k) {
            return Err(format!("unknown setting '{k}'"));
        }
        let parsed: toml::Table = toml::from_str(&format!("v = {}", v.trim()))
            .or_else(|_| toml::from_str(&format!("v = \"{}\"", v.trim())))
            .map_err(|e| format!("--set {k}: {}", e.message()))?;
        if let Some(v) = parsed.get("v") {
            table.insert(k.to_string(), v.clone());
        }
    }
    value
        .try_into()
        .map_err(|e: toml::de::Error| format!("settings: {}", e.message()))
}
