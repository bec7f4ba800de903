//! Typed YAML configuration: every node has a struct with `deny_unknown_fields` and
//! defaults for every field, loaded from `--config FILE` (or the defaults without one).

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("invalid config {path}: {source}")]
    Parse {
        path: PathBuf,
        source: serde_yaml_ng::Error,
    },
    #[error("invalid config {path}: {reason}")]
    Invalid { path: PathBuf, reason: String },
}

/// Loads a config file, or the defaults when `path` is `None`. Unknown keys are errors (the
/// struct says `deny_unknown_fields`), reported with their line and column.
pub fn load_config<T: DeserializeOwned + Default>(path: Option<&Path>) -> Result<T, ConfigError> {
    let Some(path) = path else {
        return Ok(T::default());
    };
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_owned(),
        source,
    })?;
    // An empty file means "all defaults" (YAML parses it as null).
    if text.trim().is_empty() {
        return Ok(T::default());
    }
    serde_yaml_ng::from_str(&text).map_err(|source| ConfigError::Parse {
        path: path.to_owned(),
        source,
    })
}

/// The DDS settings every node config embeds under `ros:`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RosSettings {
    /// DDS domain. Unset: `ROS_DOMAIN_ID` from the environment, else 0.
    pub domain_id: Option<u16>,
    /// Use only the loopback interface for discovery and data. Unset: true when
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (as rclpy), else false.
    pub localhost_only: Option<bool>,
    /// Seconds between health-counter logs; 0 turns them off. Unset: 5.
    pub health_period_s: Option<f64>,
}

impl RosSettings {
    pub fn domain_id(&self) -> Result<u16, String> {
        if let Some(id) = self.domain_id {
            return Ok(id);
        }
        match std::env::var("ROS_DOMAIN_ID") {
            Ok(text) if !text.trim().is_empty() => text
                .trim()
                .parse::<u16>()
                .ok()
                .filter(|id| *id <= 232)
                .ok_or_else(|| format!("ROS_DOMAIN_ID={text:?} is not a domain id (0..=232)")),
            _ => Ok(0),
        }
    }

    pub fn localhost_only(&self) -> bool {
        self.localhost_only.unwrap_or_else(|| {
            std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .is_ok_and(|v| v.eq_ignore_ascii_case("localhost"))
        })
    }

    pub fn health_period(&self) -> Option<std::time::Duration> {
        let seconds = self.health_period_s.unwrap_or(5.0);
        (seconds > 0.0 && seconds.is_finite()).then(|| std::time::Duration::from_secs_f64(seconds))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields, default)]
    struct Example {
        ros: RosSettings,
        rate_hz: f64,
    }

    fn write(text: &str) -> tempfile::NamedTempFile {
        let file = tempfile::NamedTempFile::new().expect("temp file");
        std::fs::write(file.path(), text).expect("write");
        file
    }

    #[test]
    fn defaults_without_a_file_and_for_an_empty_file() {
        assert_eq!(
            load_config::<Example>(None).expect("defaults"),
            Example::default()
        );
        let empty = write("\n");
        assert_eq!(
            load_config::<Example>(Some(empty.path())).expect("empty"),
            Example::default()
        );
    }

    #[test]
    fn unknown_keys_are_rejected_with_their_place() {
        let file = write("rate_hz: 2\nros:\n  domain_id: 3\n  localhost: true\n");
        let error = load_config::<Example>(Some(file.path()))
            .expect_err("unknown key")
            .to_string();
        assert!(error.contains("unknown field `localhost`"), "{error}");
        assert!(error.contains("line 4"), "{error}");
        assert!(
            error.contains(&file.path().display().to_string()),
            "{error}"
        );
    }

    #[test]
    fn explicit_settings_win_over_the_environment() {
        let file = write("ros:\n  domain_id: 7\n  localhost_only: true\n  health_period_s: 0\n");
        let config: Example = load_config(Some(file.path())).expect("valid");
        assert_eq!(config.ros.domain_id(), Ok(7));
        assert!(config.ros.localhost_only());
        assert_eq!(config.ros.health_period(), None);
    }
}
