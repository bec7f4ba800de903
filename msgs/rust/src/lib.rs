//! Rust mirrors of the `manigraph_msgs` ROS 2 messages (`../msg/*.msg`) and of the standard
//! messages they use. Field order is exactly the `.msg` order: CDR is positional, so a
//! reordered field would silently corrupt every peer's view. `tests/definitions.rs` checks
//! every struct against its `.msg` file.

use serde::{Deserialize, Serialize};

/// What every mirrored message knows about itself.
pub trait RosMessage: Serialize + for<'de> Deserialize<'de> {
    /// ROS package, e.g. `manigraph_msgs`.
    const PACKAGE: &'static str;
    /// Message name, e.g. `SceneGraph`.
    const NAME: &'static str;
    /// Full ROS 2 type name, e.g. `manigraph_msgs/msg/SceneGraph`.
    const TYPE_NAME: &'static str;
    /// The `.msg` text (bag schemas embed it).
    const DEFINITION: &'static str;
    /// `(field, Rust type)` in declaration order, for the definition test.
    const FIELDS: &'static [(&'static str, &'static str)];
}

/// Declares a message struct together with its ROS metadata, so the field list the test
/// checks is the struct's own.
macro_rules! ros_message {
    (
        $(#[$meta:meta])*
        $name:ident in $package:literal from $definition:literal {
            $( $(#[$field_meta:meta])* $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
        pub struct $name {
            $( $(#[$field_meta])* pub $field: $ty ),*
        }

        impl RosMessage for $name {
            const PACKAGE: &'static str = $package;
            const NAME: &'static str = stringify!($name);
            const TYPE_NAME: &'static str = concat!($package, "/msg/", stringify!($name));
            const DEFINITION: &'static str = include_str!($definition);
            const FIELDS: &'static [(&'static str, &'static str)] =
                &[$( (stringify!($field), stringify!($ty)) ),*];
        }
    };
}

ros_message! {
    /// builtin_interfaces/Time
    Time in "builtin_interfaces" from "../std_msg/Time.msg" { sec: i32, nanosec: u32 }
}

ros_message! {
    /// std_msgs/Header
    Header in "std_msgs" from "../std_msg/Header.msg" { stamp: Time, frame_id: String }
}

ros_message! {
    /// geometry_msgs/Point
    Point in "geometry_msgs" from "../std_msg/Point.msg" { x: f64, y: f64, z: f64 }
}

ros_message! {
    /// geometry_msgs/Vector3
    Vector3 in "geometry_msgs" from "../std_msg/Vector3.msg" { x: f64, y: f64, z: f64 }
}

ros_message! {
    /// geometry_msgs/Quaternion
    Quaternion in "geometry_msgs" from "../std_msg/Quaternion.msg" { x: f64, y: f64, z: f64, w: f64 }
}

ros_message! {
    /// geometry_msgs/Pose
    Pose in "geometry_msgs" from "../std_msg/Pose.msg" { position: Point, orientation: Quaternion }
}

ros_message! {
    /// One object (node) of a scene graph.
    SceneObject in "manigraph_msgs" from "../../msg/SceneObject.msg" {
        class_name: String,
        instance_id: String,
        pose: Pose,
        box_size: Vector3,
        confidence: f32,
    }
}

ros_message! {
    /// A directed relation subject -> object (one entry per relation type).
    Relation in "manigraph_msgs" from "../../msg/Relation.msg" {
        subject: u32,
        object: u32,
        relation_type: String,
    }
}

ros_message! {
    /// The scene graph of one frame.
    SceneGraph in "manigraph_msgs" from "../../msg/SceneGraph.msg" {
        header: Header,
        objects: Vec<SceneObject>,
        relations: Vec<Relation>,
        keyframe: bool,
        source_stamps: Vec<Time>,
    }
}

ros_message! {
    /// The action predicted for the newest window of scene graphs.
    ActionPrediction in "manigraph_msgs" from "../../msg/ActionPrediction.msg" {
        header: Header,
        action: String,
        confidence: f32,
        labels: Vec<String>,
        probabilities: Vec<f32>,
        window_size: u32,
        window_stamps: Vec<Time>,
        model_id: String,
    }
}

ros_message! {
    /// One detected hand.
    HandDetection in "manigraph_msgs" from "../../msg/HandDetection.msg" {
        header: Header,
        /// x_min, y_min, x_max, y_max in pixels (`box` in the .msg; a Rust keyword).
        r#box: [f32; 4],
        keypoints: Vec<Point>,
        position: Point,
        position_valid: bool,
        score: f32,
    }
}

ros_message! {
    /// One object found by the pose estimator.
    ObjectPose in "manigraph_msgs" from "../../msg/ObjectPose.msg" {
        class_name: String,
        instance_id: String,
        pose: Pose,
        dimensions: Vector3,
        projected_cuboid: Vec<Point>,
        score: f32,
    }
}

ros_message! {
    /// Every object found in one image.
    ObjectPoseArray in "manigraph_msgs" from "../../msg/ObjectPoseArray.msg" {
        header: Header,
        objects: Vec<ObjectPose>,
    }
}

/// Metadata of one mirrored message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageInfo {
    pub name: &'static str,
    pub package: &'static str,
    pub type_name: &'static str,
    pub definition: &'static str,
    pub fields: &'static [(&'static str, &'static str)],
}

const fn info<M: RosMessage>() -> MessageInfo {
    MessageInfo {
        name: M::NAME,
        package: M::PACKAGE,
        type_name: M::TYPE_NAME,
        definition: M::DEFINITION,
        fields: M::FIELDS,
    }
}

/// Every mirrored message.
pub const REGISTRY: &[MessageInfo] = &[
    info::<Time>(),
    info::<Header>(),
    info::<Point>(),
    info::<Vector3>(),
    info::<Quaternion>(),
    info::<Pose>(),
    info::<SceneObject>(),
    info::<Relation>(),
    info::<SceneGraph>(),
    info::<ActionPrediction>(),
    info::<HandDetection>(),
    info::<ObjectPose>(),
    info::<ObjectPoseArray>(),
];
