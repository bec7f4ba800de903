//! Scene graphs <-> `manigraph_msgs` messages. Bad messages (unknown classes or relations,
//! indices out of range, non-finite poses) are errors that name the offending element.

use manigraph_core::{OrientedBox, RelationSet, SceneGraph, SceneObject, Schema};
use manigraph_msgs::{
    Header, Point, Pose, Quaternion, Relation, SceneGraph as SceneGraphMsg, Time, Vector3,
};

/// A message that cannot become a scene graph.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("scene graph message {what}: {message}")]
pub struct MessageError {
    /// Which element, e.g. `objects[3].class_name`.
    pub what: String,
    pub message: String,
}

fn error(what: impl Into<String>, message: impl Into<String>) -> MessageError {
    MessageError {
        what: what.into(),
        message: message.into(),
    }
}

/// Nanoseconds since the epoch of a ROS time.
pub fn time_to_nanos(t: &Time) -> i64 {
    t.to_nanos()
}

/// The ROS time of nanoseconds since the epoch.
pub fn nanos_to_time(nanos: i64) -> Time {
    Time::from_nanos(nanos)
}

fn finite(values: &[f64], what: &str) -> Result<(), MessageError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(error(what, "non-finite value"))
    }
}

/// Camera frame the replayed dataset graphs are stamped in (datasets name none).
pub const DATASET_FRAME_ID: &str = "camera_color_optical_frame";

/// Converts a message into a single-frame scene graph; its frame number is the header
/// stamp in nanoseconds and its sequence the message's recording id.
pub fn graph_from_message(
    msg: &SceneGraphMsg,
    schema: &Schema,
) -> Result<SceneGraph, MessageError> {
    let mut graph = SceneGraph::new(msg.recording_id.clone(), time_to_nanos(&msg.header.stamp));
    for (i, o) in msg.objects.iter().enumerate() {
        let class = schema
            .objects
            .resolve(&o.class_name)
            .map_err(|e| error(format!("objects[{i}].class_name"), e.to_string()))?;
        let p = &o.pose.position;
        let q = &o.pose.orientation;
        let s = &o.box_size;
        finite(
            &[p.x, p.y, p.z, q.x, q.y, q.z, q.w, s.x, s.y, s.z],
            &format!("objects[{i}].pose/box_size"),
        )?;
        if !o.confidence.is_finite() {
            return Err(error(
                format!("objects[{i}].confidence"),
                "non-finite value",
            ));
        }
        if graph.objects.iter().any(|x| x.instance == o.instance_id) {
            return Err(error(
                format!("objects[{i}].instance_id"),
                format!("{:?} appears twice", o.instance_id),
            ));
        }
        let mut object = SceneObject::new(o.instance_id.clone(), class as u16);
        object.position = Some([p.x, p.y, p.z]);
        object.confidence = Some(f64::from(o.confidence));
        if s.x > 0.0 || s.y > 0.0 || s.z > 0.0 {
            let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
            let rotation = if norm > 0.0 {
                [q.x / norm, q.y / norm, q.z / norm, q.w / norm]
            } else {
                [0.0, 0.0, 0.0, 1.0]
            };
            object.bbox = Some(OrientedBox {
                center: [p.x, p.y, p.z],
                half_extents: [s.x / 2.0, s.y / 2.0, s.z / 2.0],
                rotation,
            });
        }
        graph.objects.push(object);
    }
    let n = graph.objects.len();
    for (k, r) in msg.relations.iter().enumerate() {
        let (s, t) = (r.subject as usize, r.object as usize);
        if s >= n || t >= n {
            return Err(error(
                format!("relations[{k}]"),
                format!("index out of range: the graph has {n} objects"),
            ));
        }
        if s == t {
            return Err(error(
                format!("relations[{k}]"),
                "relation of an object to itself",
            ));
        }
        let relation = schema
            .relations
            .resolve(&r.relation_type)
            .map_err(|e| error(format!("relations[{k}].relation_type"), e.to_string()))?;
        if relation == usize::from(schema.temporal_relation) {
            return Err(error(
                format!("relations[{k}].relation_type"),
                "temporal edges only exist inside windows",
            ));
        }
        graph.add_relation(s, t, RelationSet::single(relation as u8));
    }
    Ok(graph)
}

/// Converts a single-frame scene graph into a message (one relation entry per type).
pub fn message_from_graph(
    graph: &SceneGraph,
    schema: &Schema,
    stamp: Time,
    keyframe: bool,
) -> SceneGraphMsg {
    let objects = graph
        .objects
        .iter()
        .map(|o| {
            let (position, orientation, size) = match (&o.bbox, &o.position) {
                (Some(b), _) => (
                    b.center,
                    b.rotation,
                    [
                        2.0 * b.half_extents[0],
                        2.0 * b.half_extents[1],
                        2.0 * b.half_extents[2],
                    ],
                ),
                (None, Some(p)) => (*p, [0.0, 0.0, 0.0, 1.0], [0.0; 3]),
                (None, None) => ([0.0; 3], [0.0, 0.0, 0.0, 1.0], [0.0; 3]),
            };
            manigraph_msgs::SceneObject {
                class_name: schema
                    .objects
                    .name(o.class.into())
                    .unwrap_or("unknown")
                    .to_owned(),
                instance_id: o.instance.clone(),
                pose: Pose {
                    position: Point {
                        x: position[0],
                        y: position[1],
                        z: position[2],
                    },
                    orientation: Quaternion {
                        x: orientation[0],
                        y: orientation[1],
                        z: orientation[2],
                        w: orientation[3],
                    },
                },
                box_size: Vector3 {
                    x: size[0],
                    y: size[1],
                    z: size[2],
                },
                confidence: o.confidence.unwrap_or(1.0) as f32,
            }
        })
        .collect();
    let relations = graph
        .relations
        .iter()
        .flat_map(|r| {
            r.types.iter().map(move |t| Relation {
                subject: r.source as u32,
                object: r.target as u32,
                relation_type: schema
                    .relations
                    .name(t.into())
                    .unwrap_or("unknown")
                    .to_owned(),
            })
        })
        .collect();
    SceneGraphMsg {
        header: Header {
            stamp: stamp.clone(),
            frame_id: DATASET_FRAME_ID.to_owned(),
        },
        objects,
        relations,
        keyframe,
        source_stamps: vec![stamp],
        recording_id: graph.sequence.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph() -> (Schema, SceneGraph) {
        let schema = Schema::bimacs().expect("schema");
        let mut g = SceneGraph::new("take_0", 0);
        let mut hand = SceneObject::new("right hand_1", 15);
        hand.bbox = Some(OrientedBox::from_min_max([0.0, 0.0, 1.0], [0.1, 0.2, 1.3]));
        hand.position = hand.bbox.map(|b| b.center);
        hand.confidence = Some(0.5);
        g.objects.push(hand);
        let mut bowl = SceneObject::new("bowl_1", 0);
        bowl.position = Some([0.3, 0.0, 1.0]);
        bowl.confidence = Some(1.0);
        g.objects.push(bowl);
        g.add_relation(0, 1, RelationSet::single(3).with(14));
        (schema, g)
    }

    #[test]
    fn round_trip_keeps_classes_boxes_and_multi_relations() {
        let (schema, g) = graph();
        let stamp = nanos_to_time(1_500_000_000);
        let msg = message_from_graph(&g, &schema, stamp, true);
        assert_eq!(msg.relations.len(), 2);
        let back = graph_from_message(&msg, &schema).expect("convert");
        assert_eq!(back.frames, vec![1_500_000_000]);
        assert_eq!(back.sequence, "take_0");
        assert_eq!(back.relations, g.relations);
        assert_eq!(back.objects[0].class, 15);
        let (a, b) = (
            back.objects[0].bbox.expect("box"),
            g.objects[0].bbox.expect("box"),
        );
        for i in 0..3 {
            assert!((a.half_extents[i] - b.half_extents[i]).abs() < 1e-12);
        }
        assert_eq!(time_to_nanos(&nanos_to_time(-5)), -5);
    }

    #[test]
    fn bad_messages_name_the_element() {
        let (schema, g) = graph();
        let good = message_from_graph(&g, &schema, nanos_to_time(0), true);
        let mut m = good.clone();
        m.objects[1].class_name = "spaceship".into();
        assert_eq!(
            graph_from_message(&m, &schema).expect_err("class").what,
            "objects[1].class_name"
        );
        let mut m = good.clone();
        m.objects[0].pose.position.x = f64::NAN;
        assert!(
            graph_from_message(&m, &schema)
                .expect_err("nan")
                .message
                .contains("non-finite")
        );
        let mut m = good.clone();
        m.relations[0].object = 9;
        assert_eq!(
            graph_from_message(&m, &schema).expect_err("index").what,
            "relations[0]"
        );
        let mut m = good;
        m.relations[1].relation_type = "hugging".into();
        assert_eq!(
            graph_from_message(&m, &schema).expect_err("relation").what,
            "relations[1].relation_type"
        );
    }
}
