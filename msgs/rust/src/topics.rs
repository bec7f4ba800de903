//! The one registry of topics: name, message type and QoS. Every publisher and subscriber of
//! the project (nodes, recorder, player, tests) takes its topic from here, so a name or a QoS
//! can never differ between the two ends. Plain data (no DDS): the runtime turns a
//! [`QosPreset`] into a `ros2-client` profile, the bag writer into rosbag2 YAML.

use std::marker::PhantomData;

use crate::{
    ActionPrediction, CameraInfo, HandDetection, Image, MarkerArray, ObjectPoseArray, RosMessage,
    SceneGraph, SynchronizedFrame,
};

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

/// The policies a preset stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosPolicy {
    pub reliable: bool,
    pub transient_local: bool,
    /// Keep-last depth.
    pub depth: u32,
}

impl QosPreset {
    pub const fn policy(self) -> QosPolicy {
        match self {
            QosPreset::SensorData => QosPolicy {
                reliable: false,
                transient_local: false,
                depth: 5,
            },
            QosPreset::SceneState => QosPolicy {
                reliable: true,
                transient_local: true,
                depth: 100,
            },
            QosPreset::LatestState => QosPolicy {
                reliable: true,
                transient_local: true,
                depth: 10,
            },
        }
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
pub const SYNCHRONIZED_FRAME: TopicSpec<SynchronizedFrame> =
    TopicSpec::new("/synchronized_frame", QosPreset::SensorData);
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
        SYNCHRONIZED_FRAME.info(),
    ]
}

/// The registered topic with this name.
pub fn topic(name: &str) -> Option<TopicInfo> {
    topics().into_iter().find(|t| t.name == name)
}

/// Something to do with a registered topic whose message type is only known at run time
/// (the recorder, the player, `topic_echo`): [`visit_topic`] calls `visit` with the typed
/// spec.
pub trait TopicVisitor {
    type Output;
    fn visit<M: RosMessage + Send + Sync + 'static>(self, spec: TopicSpec<M>) -> Self::Output;
}

/// Calls `visitor` with the typed spec of the registered topic `name`; `None` if no such
/// topic is registered.
pub fn visit_topic<V: TopicVisitor>(name: &str, visitor: V) -> Option<V::Output> {
    Some(match name {
        n if n == SCENE_GRAPH.name => visitor.visit(SCENE_GRAPH),
        n if n == ACTION_PREDICTION.name => visitor.visit(ACTION_PREDICTION),
        n if n == HAND_DETECTION.name => visitor.visit(HAND_DETECTION),
        n if n == OBJECT_POSES.name => visitor.visit(OBJECT_POSES),
        n if n == COLOR_IMAGE.name => visitor.visit(COLOR_IMAGE),
        n if n == DEPTH_IMAGE.name => visitor.visit(DEPTH_IMAGE),
        n if n == CAMERA_INFO.name => visitor.visit(CAMERA_INFO),
        n if n == OBJECT_MARKERS.name => visitor.visit(OBJECT_MARKERS),
        n if n == SCENE_GRAPH_MARKERS.name => visitor.visit(SCENE_GRAPH_MARKERS),
        n if n == SYNCHRONIZED_FRAME.name => visitor.visit(SYNCHRONIZED_FRAME),
        _ => return None,
    })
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
            assert!(crate::message_info(t.type_name).is_some());
        }
        assert_eq!(topic("/action_prediction"), Some(ACTION_PREDICTION.info()));
        // Every registered topic is reachable through the typed dispatch.
        struct TypeName;
        impl TopicVisitor for TypeName {
            type Output = &'static str;
            fn visit<M: RosMessage + Send + Sync + 'static>(self, _: TopicSpec<M>) -> &'static str {
                M::TYPE_NAME
            }
        }
        for t in &all {
            assert_eq!(visit_topic(t.name, TypeName), Some(t.type_name));
        }
        assert_eq!(visit_topic("/nope", TypeName), None);
        assert_eq!(topic("/nope"), None);
    }

    #[test]
    fn presets_say_what_they_promise() {
        assert!(!QosPreset::SensorData.policy().reliable);
        let latest = QosPreset::LatestState.policy();
        assert!(latest.reliable && latest.transient_local);
        assert_eq!(QosPreset::SceneState.policy().depth, 100);
    }
}
