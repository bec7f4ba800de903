//! rosbag2 `metadata.yaml`, version 9 (the layout `ros2 bag` and `rosbags` write).

use manigraph_msgs::topics::QosPreset;
use serde::{Deserialize, Serialize};

use crate::BagTopic;

/// `{sec, nsec}` as rosbag2 writes durations in QoS profiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct QosDuration {
    pub sec: i64,
    pub nsec: u64,
}

/// rosbag2 writes an unset duration as the largest value.
const UNSET: QosDuration = QosDuration {
    sec: 2_147_483_647,
    nsec: 4_294_967_295,
};

/// One `offered_qos_profiles` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QosProfileEntry {
    pub history: String,
    pub depth: u32,
    pub reliability: String,
    pub durability: String,
    pub deadline: QosDuration,
    pub lifespan: QosDuration,
    pub liveliness: String,
    pub liveliness_lease_duration: QosDuration,
    pub avoid_ros_namespace_conventions: bool,
}

impl QosProfileEntry {
    pub fn from_preset(preset: QosPreset) -> Self {
        let policy = preset.policy();
        Self {
            history: "keep_last".into(),
            depth: policy.depth,
            reliability: if policy.reliable {
                "reliable"
            } else {
                "best_effort"
            }
            .into(),
            durability: if policy.transient_local {
                "transient_local"
            } else {
                "volatile"
            }
            .into(),
            deadline: UNSET,
            lifespan: UNSET,
            liveliness: "automatic".into(),
            liveliness_lease_duration: UNSET,
            avoid_ros_namespace_conventions: false,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nanoseconds {
    pub nanoseconds: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NanosecondsSinceEpoch {
    pub nanoseconds_since_epoch: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicMetadata {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub serialization_format: String,
    /// A list in version 9; a YAML string in older versions.
    #[serde(default)]
    pub offered_qos_profiles: serde_yaml_ng::Value,
    #[serde(default)]
    pub type_description_hash: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicWithCount {
    pub topic_metadata: TopicMetadata,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileInformation {
    pub path: String,
    pub starting_time: NanosecondsSinceEpoch,
    pub duration: Nanoseconds,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagInformation {
    pub version: u32,
    pub storage_identifier: String,
    pub duration: Nanoseconds,
    pub starting_time: NanosecondsSinceEpoch,
    pub message_count: u64,
    pub topics_with_message_count: Vec<TopicWithCount>,
    #[serde(default)]
    pub compression_format: String,
    #[serde(default)]
    pub compression_mode: String,
    pub relative_file_paths: Vec<String>,
    #[serde(default)]
    pub files: Vec<FileInformation>,
    #[serde(default)]
    pub custom_data: Option<serde_yaml_ng::Value>,
    #[serde(default)]
    pub ros_distro: String,
}

/// The whole `metadata.yaml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagMetadata {
    pub rosbag2_bagfile_information: BagInformation,
}

impl BagMetadata {
    pub fn new(
        file: &str,
        start_ns: u64,
        duration_ns: u64,
        topics: &[(BagTopic, String, u64)],
    ) -> Self {
        let message_count = topics.iter().map(|(_, _, n)| n).sum();
        let topics_with_message_count = topics
            .iter()
            .map(|(topic, hash, count)| TopicWithCount {
                topic_metadata: TopicMetadata {
                    name: topic.name.clone(),
                    type_name: topic.type_name.clone(),
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: serde_yaml_ng::to_value(&topic.qos)
                        .unwrap_or(serde_yaml_ng::Value::Null),
                    type_description_hash: hash.clone(),
                },
                message_count: *count,
            })
            .collect();
        Self {
            rosbag2_bagfile_information: BagInformation {
                version: 9,
                storage_identifier: "mcap".into(),
                duration: Nanoseconds {
                    nanoseconds: duration_ns,
                },
                starting_time: NanosecondsSinceEpoch {
                    nanoseconds_since_epoch: start_ns,
                },
                message_count,
                topics_with_message_count,
                compression_format: String::new(),
                compression_mode: String::new(),
                relative_file_paths: vec![file.to_owned()],
                files: vec![FileInformation {
                    path: file.to_owned(),
                    starting_time: NanosecondsSinceEpoch {
                        nanoseconds_since_epoch: start_ns,
                    },
                    duration: Nanoseconds {
                        nanoseconds: duration_ns,
                    },
                    message_count,
                }],
                custom_data: None,
                ros_distro: "kilted".into(),
            },
        }
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        serde_yaml_ng::from_str(text).map_err(|e| e.to_string())
    }

    pub fn file_yaml(&self) -> Result<String, String> {
        serde_yaml_ng::to_string(self).map_err(|e| e.to_string())
    }

    /// The inner mapping, as rosbag2 embeds it in the MCAP metadata record.
    pub fn information_yaml(&self) -> Result<String, String> {
        serde_yaml_ng::to_string(&self.rosbag2_bagfile_information).map_err(|e| e.to_string())
    }

    pub fn message_count(&self, topic: &str) -> Option<u64> {
        self.rosbag2_bagfile_information
            .topics_with_message_count
            .iter()
            .find(|t| t.topic_metadata.name == topic)
            .map(|t| t.message_count)
    }
}
