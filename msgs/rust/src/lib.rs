//! Rust mirrors of the `manigraph_msgs` ROS 2 messages (`../msg/*.msg`) and of the standard
//! messages they use. Field order is exactly the `.msg` order: CDR is positional, so a
//! reordered field would silently corrupt every peer's view. `tests/definitions.rs` checks
//! every struct against its `.msg` file.

use serde::{Deserialize, Serialize};

pub mod cdr;
pub mod topics;

/// What every mirrored message knows about itself.
pub trait RosMessage: Serialize + for<'de> Deserialize<'de> + std::fmt::Debug + Clone {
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

impl Time {
    /// Nanoseconds since the epoch.
    pub fn to_nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// The time `nanos` nanoseconds after the epoch.
    pub fn from_nanos(nanos: i64) -> Self {
        Self {
            sec: nanos.div_euclid(1_000_000_000) as i32,
            nanosec: nanos.rem_euclid(1_000_000_000) as u32,
        }
    }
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
        recording_id: String,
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

ros_message! {
    /// builtin_interfaces/Duration
    Duration in "builtin_interfaces" from "../std_msg/Duration.msg" { sec: i32, nanosec: u32 }
}

ros_message! {
    /// std_msgs/ColorRGBA
    ColorRGBA in "std_msgs" from "../std_msg/ColorRGBA.msg" { r: f32, g: f32, b: f32, a: f32 }
}

ros_message! {
    /// sensor_msgs/Image: `data` holds `step * height` bytes.
    Image in "sensor_msgs" from "../std_msg/Image.msg" {
        header: Header,
        height: u32,
        width: u32,
        encoding: String,
        is_bigendian: u8,
        step: u32,
        // As one byte block, not element by element (same CDR bytes, ~100x faster).
        #[serde(with = "serde_bytes")]
        data: Vec<u8>,
    }
}

ros_message! {
    /// sensor_msgs/RegionOfInterest
    RegionOfInterest in "sensor_msgs" from "../std_msg/RegionOfInterest.msg" {
        x_offset: u32,
        y_offset: u32,
        height: u32,
        width: u32,
        do_rectify: bool,
    }
}

ros_message! {
    /// sensor_msgs/CameraInfo: `k` 3x3, `r` 3x3, `p` 3x4, all row-major.
    CameraInfo in "sensor_msgs" from "../std_msg/CameraInfo.msg" {
        header: Header,
        height: u32,
        width: u32,
        distortion_model: String,
        d: Vec<f64>,
        k: [f64; 9],
        r: [f64; 9],
        p: [f64; 12],
        binning_x: u32,
        binning_y: u32,
        roi: RegionOfInterest,
    }
}

ros_message! {
    /// sensor_msgs/CompressedImage
    CompressedImage in "sensor_msgs" from "../std_msg/CompressedImage.msg" {
        header: Header,
        format: String,
        #[serde(with = "serde_bytes")]
        data: Vec<u8>,
    }
}

ros_message! {
    /// visualization_msgs/UVCoordinate
    UVCoordinate in "visualization_msgs" from "../std_msg/UVCoordinate.msg" { u: f32, v: f32 }
}

ros_message! {
    /// visualization_msgs/MeshFile
    MeshFile in "visualization_msgs" from "../std_msg/MeshFile.msg" {
        filename: String,
        #[serde(with = "serde_bytes")]
        data: Vec<u8>,
    }
}

ros_message! {
    /// visualization_msgs/Marker (constants: [`Marker::CUBE`], [`Marker::ADD`], ...).
    Marker in "visualization_msgs" from "../std_msg/Marker.msg" {
        header: Header,
        ns: String,
        id: i32,
        /// `type` in the .msg (a Rust keyword).
        r#type: i32,
        action: i32,
        pose: Pose,
        scale: Vector3,
        color: ColorRGBA,
        lifetime: Duration,
        frame_locked: bool,
        points: Vec<Point>,
        colors: Vec<ColorRGBA>,
        texture_resource: String,
        texture: CompressedImage,
        uv_coordinates: Vec<UVCoordinate>,
        text: String,
        mesh_resource: String,
        mesh_file: MeshFile,
        mesh_use_embedded_materials: bool,
    }
}

impl Marker {
    pub const ARROW: i32 = 0;
    pub const CUBE: i32 = 1;
    pub const SPHERE: i32 = 2;
    pub const LINE_LIST: i32 = 5;
    pub const TEXT_VIEW_FACING: i32 = 9;
    pub const ADD: i32 = 0;
    pub const DELETE: i32 = 2;
    pub const DELETEALL: i32 = 3;
}

ros_message! {
    /// visualization_msgs/MarkerArray
    MarkerArray in "visualization_msgs" from "../std_msg/MarkerArray.msg" { markers: Vec<Marker> }
}

ros_message! {
    /// One camera frame with the detections made from it, paired by capture stamp.
    SynchronizedFrame in "manigraph_msgs" from "../../msg/SynchronizedFrame.msg" {
        header: Header,
        color: Image,
        depth: Image,
        camera_info: CameraInfo,
        object_poses: ObjectPoseArray,
        hand: HandDetection,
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
    info::<Duration>(),
    info::<ColorRGBA>(),
    info::<Image>(),
    info::<RegionOfInterest>(),
    info::<CameraInfo>(),
    info::<CompressedImage>(),
    info::<UVCoordinate>(),
    info::<MeshFile>(),
    info::<Marker>(),
    info::<MarkerArray>(),
    info::<SynchronizedFrame>(),
];

/// The mirrored message with this full type name (`pkg/msg/Name` or `pkg/Name`).
pub fn message_info(type_name: &str) -> Option<&'static MessageInfo> {
    let (package, name) = split_type_name(type_name)?;
    REGISTRY
        .iter()
        .find(|m| m.package == package && m.name == name)
}

fn split_type_name(type_name: &str) -> Option<(&str, &str)> {
    let mut parts = type_name.split('/');
    let package = parts.next()?;
    let name = match (parts.next()?, parts.next()) {
        ("msg", Some(name)) => name,
        (name, None) => name,
        _ => return None,
    };
    Some((package, name))
}

const PRIMITIVE_TYPES: [&str; 16] = [
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring", "duration",
];

/// `(type, name)` of every field line of a `.msg` text; comments and constants skipped.
pub fn parse_fields(definition: &str) -> Vec<(String, String)> {
    definition
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty() && !l.contains('='))
        .filter_map(|l| {
            let mut parts = l.split_whitespace();
            Some((parts.next()?.to_owned(), parts.next()?.to_owned()))
        })
        .collect()
}

/// The message types a definition's fields use, as `pkg/Name`, in first-use order
/// (same-package names qualified with `package`).
fn direct_dependencies(info: &MessageInfo) -> Vec<String> {
    let mut deps = Vec::new();
    for (ty, _) in parse_fields(info.definition) {
        let base = ty.split('[').next().unwrap_or(&ty);
        let base = base.split("<=").next().unwrap_or(base);
        if PRIMITIVE_TYPES.contains(&base) || base.starts_with("string<") {
            continue;
        }
        let qualified = if base.contains('/') {
            base.to_owned()
        } else {
            format!("{}/{base}", info.package)
        };
        if !deps.contains(&qualified) {
            deps.push(qualified);
        }
    }
    deps
}

/// The rosbag2 `ros2msg` schema of a message: its definition, then every message it uses
/// (transitively) after a line of 80 `=` and `MSG: pkg/Name`. The error names the first
/// dependency that has no mirror.
pub fn schema_text(info: &MessageInfo) -> Result<String, String> {
    let mut text = info.definition.trim_end().to_owned();
    text.push('\n');
    let mut seen: Vec<String> = Vec::new();
    let mut queue = direct_dependencies(info);
    while let Some(dep) = (!queue.is_empty()).then(|| queue.remove(0)) {
        if seen.contains(&dep) {
            continue;
        }
        let dep_info = message_info(&dep).ok_or_else(|| dep.clone())?;
        text.push_str(&"=".repeat(80));
        text.push_str(&format!("\nMSG: {dep}\n"));
        text.push_str(dep_info.definition.trim_end());
        text.push('\n');
        queue.extend(direct_dependencies(dep_info));
        seen.push(dep);
    }
    Ok(text)
}

/// Field type ids of `type_description_interfaces/FieldType` (REP 2011).
fn primitive_type_id(base: &str) -> Option<u8> {
    Some(match base {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "char" => 13,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        _ => return None,
    })
}

/// `{"name": ..., "type": {...}}` of one field, as Python's `json.dumps` writes it, and the
/// nested type it refers to (`pkg/msg/Name`), if any.
fn field_description(
    package: &str,
    ty: &str,
    name: &str,
) -> Result<(String, Option<String>), String> {
    let (base, increment, capacity) = match ty.split_once('[') {
        None => (ty, 0, 0),
        Some((base, rest)) => {
            let inside = rest.trim_end_matches(']');
            if inside.is_empty() {
                (base, 144, 0)
            } else if let Some(bound) = inside.strip_prefix("<=") {
                (base, 96, bound.parse().map_err(|_| ty.to_owned())?)
            } else {
                (base, 48, inside.parse().map_err(|_| ty.to_owned())?)
            }
        }
    };
    let (type_id, string_capacity, nested) = if let Some(bound) = base.strip_prefix("string<=") {
        (21, bound.parse::<u64>().map_err(|_| ty.to_owned())?, None)
    } else if let Some(id) = primitive_type_id(base) {
        (id, 0, None)
    } else {
        let (pkg, msg) = base.split_once('/').unwrap_or((package, base));
        (1, 0, Some(format!("{pkg}/msg/{msg}")))
    };
    let nested_name = nested.clone().unwrap_or_default();
    Ok((
        format!(
            "{{\"name\": \"{name}\", \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \"string_capacity\": {string_capacity}, \"nested_type_name\": \"{nested_name}\"}}}}",
            u32::from(type_id) + increment
        ),
        nested,
    ))
}

fn struct_description(
    info: &MessageInfo,
    referenced: &mut std::collections::BTreeMap<String, String>,
) -> Result<String, String> {
    let mut fields = Vec::new();
    let parsed = parse_fields(info.definition);
    let parsed = if parsed.is_empty() {
        vec![(
            "uint8".to_owned(),
            "structure_needs_at_least_one_member".to_owned(),
        )]
    } else {
        parsed
    };
    for (ty, name) in parsed {
        let (text, nested) = field_description(info.package, &ty, &name)?;
        fields.push(text);
        if let Some(nested) = nested
            && !referenced.contains_key(&nested)
        {
            let nested_info = message_info(&nested).ok_or_else(|| nested.clone())?;
            // Placeholder first: a type refers to itself at most through this map.
            referenced.insert(nested.clone(), String::new());
            let text = struct_description(nested_info, referenced)?;
            referenced.insert(nested, text);
        }
    }
    Ok(format!(
        "{{\"type_name\": \"{}\", \"fields\": [{}]}}",
        info.type_name,
        fields.join(", ")
    ))
}

/// The ROS 2 type hash (`RIHS01_<sha256>`, REP 2011) of a message: what rosidl writes into
/// the generated code and rosbag2 into `metadata.yaml`. The error names an unmirrored type
/// or a malformed field type.
pub fn type_hash(info: &MessageInfo) -> Result<String, String> {
    use sha2::{Digest, Sha256};
    let mut referenced = std::collections::BTreeMap::new();
    let main = struct_description(info, &mut referenced)?;
    let referenced: Vec<String> = referenced.into_values().collect();
    let json = format!(
        "{{\"type_description\": {main}, \"referenced_type_descriptions\": [{}]}}",
        referenced.join(", ")
    );
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}
