//! The one registry of topics: name, message type and QoS. Every publisher and subscriber of
//! the project (nodes, recorder, player, tests) takes its topic from here, so a name or a QoS
//! can never differ between the two ends.

use std::marker::PhantomData;
use std::time::Duration;

use manigraph_msgs::{
    ActionPrediction, CameraInfo, HandDetection, Image, MarkerArray, ObjectPoseArray, RosMessage,
    SceneGraph,
};
use ros2_client::QosProfile;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};

/// QoS presets. Sensor data may be dropped (a newer frame follows); graphs and predictions
/// are state: reliable, and transient local so a late joiner gets the latest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosPreset {
    /// Camera frames and detections: best effort, volatile, keep last 5.
    SensorData,
    /// Scene graphs: reliable, transient local, keep last 100 (a window of keyframes must
    /// not lose a graph; the depth covers a burst of replayed graphs).
    SceneState,
    /// Predictions: reliable, transient local, keep last 10 (a late joiner gets the latest
    /// few, newest last; a briefly slow reader loses none).
    LatestState,
}

impl QosPreset {
    pub fn profile(self) -> QosProfile {
        let base = QosProfile::publisher_default();
        match self {
            QosPreset::SensorData => base
                .reliability(Reliability::BestEffort)
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 5 }),
            QosPreset::SceneState => base
                .reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 100 }),
            QosPreset::LatestState => base
                .reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 10 }),
        }
    }

    /// This preset as one rosbag2 (metadata version 9) `offered_qos_profiles` entry, YAML.
    pub fn rosbag2_yaml(self) -> String {
        let (depth, reliability, durability) = match self {
            QosPreset::SensorData => (5, "best_effort", "volatile"),
            QosPreset::SceneState => (100, "reliable", "transient_local"),
            QosPreset::LatestState => (10, "reliable", "transient_local"),
        };
        // rosbag2 writes an unset duration as the largest (sec, nsec).
        let unset = "{sec: 2147483647, nsec: 4294967295}";
        format!(
            "- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  deadline: {unset}\n  lifespan: {unset}\n  liveliness: automatic\n  liveliness_lease_duration: {unset}\n  avoid_ros_namespace_conventions: false\n"
        )
    }
}

/// A registered topic carrying messages of type `M`.
#[derive(Debug)]
pub struct TopicSpec<M> {
    /// Absolute ROS name, e.g. `/scene_graph`.
    pub name: &'static str,
    pub qos: QosPreset,
    message: PhantomData<fn() -> M>,
}

// Manual impls: `M` itself need not be `Clone`/`Copy` for the spec to be.
impl<M> Clone for TopicSpec<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for TopicSpec<M> {}

impl<M: RosMessage> TopicSpec<M> {
    pub const fn new(name: &'static str, qos: QosPreset) -> Self {
        Self {
            name,
            qos,
            message: PhantomData,
        }
    }

    pub fn info(&self) -> TopicInfo {
        TopicInfo {
            name: self.name,
            type_name: M::TYPE_NAME,
            qos: self.qos,
        }
    }
}

/// Untyped view of a registered topic (for the recorder, the player and docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicInfo {
    pub name: &'static str,
    /// `pkg/msg/Name`.
    pub type_name: &'static str,
    pub qos: QosPreset,
}

pub const SCENE_GRAPH: TopicSpec<SceneGraph> =
    TopicSpec::new("/scene_graph", QosPreset::SceneState);
pub const ACTION_PREDICTION: TopicSpec<ActionPrediction> =
    TopicSpec::new("/action_prediction", QosPreset::LatestState);
pub const HAND_DETECTION: TopicSpec<HandDetection> =
    TopicSpec::new("/hand_detection", QosPreset::SensorData);
pub const OBJECT_POSES: TopicSpec<ObjectPoseArray> =
    TopicSpec::new("/object_poses", QosPreset::SensorData);
pub const COLOR_IMAGE: TopicSpec<Image> =
    TopicSpec::new("/camera/color/image_raw", QosPreset::SensorData);
pub const DEPTH_IMAGE: TopicSpec<Image> = TopicSpec::new(
    "/camera/aligned_depth_to_color/image_raw",
    QosPreset::SensorData,
);
pub const CAMERA_INFO: TopicSpec<CameraInfo> =
    TopicSpec::new("/camera/color/camera_info", QosPreset::SensorData);
pub const OBJECT_MARKERS: TopicSpec<MarkerArray> =
    TopicSpec::new("/object_markers", QosPreset::SensorData);
pub const SCENE_GRAPH_MARKERS: TopicSpec<MarkerArray> =
    TopicSpec::new("/scene_graph_markers", QosPreset::SensorData);

/// Every registered topic.
pub fn topics() -> Vec<TopicInfo> {
    vec![
        SCENE_GRAPH.info(),
        ACTION_PREDICTION.info(),
        HAND_DETECTION.info(),
        OBJECT_POSES.info(),
        COLOR_IMAGE.info(),
        DEPTH_IMAGE.info(),
        CAMERA_INFO.info(),
        OBJECT_MARKERS.info(),
        SCENE_GRAPH_MARKERS.info(),
    ]
}

/// The registered topic with this name.
pub fn topic(name: &str) -> Option<TopicInfo> {
    topics().into_iter().find(|t| t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_absolute_ros_names() {
        let all = topics();
        for (i, t) in all.iter().enumerate() {
            assert!(
                t.name.starts_with('/') && !t.name.ends_with('/'),
                "{}",
                t.name
            );
            assert!(
                t.name[1..].split('/').all(|part| !part.is_empty()
                    && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')),
                "{}",
                t.name
            );
            assert!(all[i + 1..].iter().all(|o| o.name != t.name), "{}", t.name);
            assert!(manigraph_msgs::message_info(t.type_name).is_some());
        }
        assert_eq!(topic("/action_prediction"), Some(ACTION_PREDICTION.info()));
        assert_eq!(topic("/nope"), None);
    }

    #[test]
    fn presets_say_what_they_promise() {
        let sensor = QosPreset::SensorData.profile();
        assert_eq!(sensor.reliability, Reliability::BestEffort);
        assert_eq!(sensor.durability, Durability::Volatile);
        let latest = QosPreset::LatestState.profile();
        assert!(matches!(latest.reliability, Reliability::Reliable { .. }));
        assert_eq!(latest.durability, Durability::TransientLocal);
        assert_eq!(latest.history, History::KeepLast { depth: 10 });
        assert!(QosPreset::SceneState.rosbag2_yaml().contains("depth: 100"));
    }
}
