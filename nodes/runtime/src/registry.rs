//! The topic registry (defined, DDS-free, in `manigraph_msgs::topics`) and the
//! `ros2-client` QoS profile of each preset: the same object for topic and reader/writer.

use std::time::Duration;

pub use manigraph_msgs::topics::*;
use ros2_client::QosProfile;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};

/// The `ros2-client` profile of a preset.
pub fn qos_profile(preset: QosPreset) -> QosProfile {
    let policy = preset.policy();
    let reliability = if policy.reliable {
        // A full send window makes the writer wait (back-pressure), not drop.
        Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        }
    } else {
        Reliability::BestEffort
    };
    let durability = if policy.transient_local {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    };
    QosProfile::publisher_default()
        .reliability(reliability)
        .durability(durability)
        .history(History::KeepLast {
            depth: policy.depth as usize,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_follow_the_presets() {
        let sensor = qos_profile(QosPreset::SensorData);
        assert_eq!(sensor.reliability, Reliability::BestEffort);
        assert_eq!(sensor.durability, Durability::Volatile);
        let latest = qos_profile(QosPreset::LatestState);
        assert!(matches!(latest.reliability, Reliability::Reliable { .. }));
        assert_eq!(latest.durability, Durability::TransientLocal);
        assert_eq!(latest.history, History::KeepLast { depth: 10 });
    }
}
