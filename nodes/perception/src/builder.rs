//! The scene-graph builder as a plain struct: one frame's object poses (and hand detection)
//! in, one `SceneGraph` message out. Object classes are relabelled through a map (as the
//! thesis mapped YCB objects to MANIAC classes); relations are SAT touching / no connection
//! for every ordered pair (MANIAC graphs list every pair); keyframes when the relations
//! change and the change held for `hold_frames` frames.

use std::collections::BTreeSet;

use indexmap::IndexMap;
use manigraph_core::Schema;
use manigraph_msgs::{
    CameraInfo, HandDetection, Header, ObjectPoseArray, Pose, Quaternion, Relation, SceneGraph,
    SceneObject, Vector3,
};
#[cfg(test)]
use manigraph_msgs::{Point, Time};
use serde::{Deserialize, Serialize};

use crate::geometry::{Intrinsics, OrientedBox};
use crate::keyframes::{KeyframeDetector, RelationKey};
use crate::relations::{BoxContact, HandObservation, box_contact, hand_near_box, hand_touches};
use crate::tracks::{ObjectTracks, TrackConfig};

/// Builder settings (YAML `builder:` section; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BuilderConfig {
    /// Boxes closer than this (SAT separation, metres) touch.
    pub touching_margin_m: f64,
    /// A hand over an object touches it when its depth is this close to the object's
    /// depth range (metres).
    pub hand_depth_threshold_m: f64,
    /// How hand-object touching is decided (see [`HandTest`]).
    pub hand_test: HandTest,
    /// `point_to_box`: the hand position within this distance of the object's box touches
    /// (half a hand's thickness plus the touching margin, for the hand's centre).
    pub hand_contact_distance_m: f64,
    /// Frames a relation change must hold before it makes a keyframe.
    pub hold_frames: usize,
    /// Which relations' changes make keyframes (see [`KeyframeRelations`]).
    pub keyframe_relations: KeyframeRelations,
    /// Objects kept through short misses and new ones confirmed first (see
    /// [`crate::tracks`]); the default passes the detections through.
    pub object_tracks: TrackConfig,
    /// Detector class -> vocabulary class (e.g. `sugar_box: Box`); classes already in the
    /// vocabulary pass unchanged.
    pub class_map: IndexMap<String, String>,
    /// Vocabulary class of the hand node.
    pub hand_class: String,
    /// Add `noconnection` edges between every non-touching pair (MANIAC's graphs do).
    pub noconnection_edges: bool,
    /// Objects with a lower detection score are left out.
    pub min_score: f32,
    /// Copied into every graph (a live camera: empty).
    pub recording_id: String,
    /// Intrinsics for the hand test; unset: from `/camera/color/camera_info`.
    pub camera: Option<Intrinsics>,
}

impl Default for BuilderConfig {
    fn default() -> Self {
        Self {
            touching_margin_m: 0.02,
            hand_depth_threshold_m: 0.05,
            hand_test: HandTest::Thesis,
            hand_contact_distance_m: 0.035,
            hold_frames: 5,
            keyframe_relations: KeyframeRelations::All,
            object_tracks: TrackConfig::default(),
            class_map: IndexMap::new(),
            hand_class: "Hand".into(),
            noconnection_edges: true,
            min_score: 0.0,
            recording_id: String::new(),
            camera: None,
        }
    }
}

/// The relations whose changes make keyframes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeyframeRelations {
    /// Every relation, `noconnection` included: an object appearing or leaving (a node
    /// and its `noconnection` edges) is a change (the thesis's graphs).
    All,
    /// Only touching: an object that appears or leaves without touching anything, e.g. a
    /// bystander a network finds in some frames only, is not an event (as in a SEC, whose
    /// events are touching changes).
    Touching,
    /// Touching, and the hand entering or leaving the view (MANIAC's demonstrations start
    /// and end with keyframes without the hand); other objects that come and go without
    /// touching anything are no events.
    TouchingAndHand,
}

/// Hand-object touching tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandTest {
    /// The thesis: the hand's 2D box overlaps the projected front or rear face, and its depth
    /// is within `hand_depth_threshold_m` of the object's depth range.
    Thesis,
    /// The hand's 3D position within `hand_contact_distance_m` of the object's box.
    PointToBox,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BuilderError {
    #[error("class_map maps {from:?} to {to:?}, which is not in the {vocabulary} vocabulary")]
    UnknownTarget {
        from: String,
        to: String,
        vocabulary: String,
    },
    #[error("hand_class {0:?} is not in the vocabulary")]
    UnknownHandClass(String),
    #[error("hold_frames must be at least 1")]
    HoldFrames,
}

/// One built graph and what was left out of it (and why).
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltGraph {
    pub graph: SceneGraph,
    pub warnings: Vec<String>,
}

#[derive(Clone)]
struct Node {
    class_name: String,
    instance_id: String,
    pose: Pose,
    size: Vector3,
    confidence: f32,
    shape: Node3d,
}

#[derive(Clone)]
enum Node3d {
    Object(OrientedBox),
    Hand(HandShape),
}

#[derive(Clone)]
struct HandShape {
    observation: HandObservation,
    position: [f64; 3],
}

pub struct SceneGraphBuilder {
    config: BuilderConfig,
    schema: Schema,
    camera: Option<Intrinsics>,
    keyframes: KeyframeDetector,
    tracks: ObjectTracks<Node>,
}

impl SceneGraphBuilder {
    pub fn new(config: BuilderConfig, schema: Schema) -> Result<Self, BuilderError> {
        for (from, to) in &config.class_map {
            if schema.objects.resolve(to).is_err() {
                return Err(BuilderError::UnknownTarget {
                    from: from.clone(),
                    to: to.clone(),
                    vocabulary: schema.name.clone(),
                });
            }
        }
        if schema.objects.resolve(&config.hand_class).is_err() {
            return Err(BuilderError::UnknownHandClass(config.hand_class.clone()));
        }
        if config.hold_frames == 0 {
            return Err(BuilderError::HoldFrames);
        }
        Ok(Self {
            camera: config.camera,
            keyframes: KeyframeDetector::new(config.hold_frames),
            tracks: ObjectTracks::new(config.object_tracks),
            config,
            schema,
        })
    }

    /// Takes the intrinsics from a `CameraInfo` (its projection matrix P) unless the config
    /// fixed them.
    pub fn set_camera_info(&mut self, info: &CameraInfo) {
        if self.config.camera.is_none() && info.p[0] > 0.0 && info.p[5] > 0.0 {
            self.camera = Some(Intrinsics {
                fx: info.p[0],
                fy: info.p[5],
                cx: info.p[2],
                cy: info.p[6],
            });
        }
    }

    /// The vocabulary class of a detector class (through `class_map`, else as named).
    fn class_of(&self, detector_class: &str) -> Option<String> {
        let name = self
            .config
            .class_map
            .get(detector_class)
            .map_or(detector_class, String::as_str);
        let id = self.schema.objects.resolve(name).ok()?;
        self.schema.objects.name(id).ok().map(str::to_owned)
    }

    /// Builds the graph of one frame.
    pub fn process(&mut self, poses: &ObjectPoseArray, hand: Option<&HandDetection>) -> BuiltGraph {
        let mut warnings = Vec::new();
        let mut nodes: Vec<Node> = Vec::new();
        // Per node, its id for the tracks (`None`: the detection had none).
        let mut track_ids: Vec<Option<String>> = Vec::new();
        for (i, object) in poses.objects.iter().enumerate() {
            if object.score < self.config.min_score {
                continue;
            }
            let Some(class_name) = self.class_of(&object.class_name) else {
                warnings.push(format!(
                    "objects[{i}]: class {:?} is neither in class_map nor in the {} vocabulary: left out",
                    object.class_name, self.schema.name
                ));
                continue;
            };
            let Some(shape) = OrientedBox::from_pose(&object.pose, &object.dimensions) else {
                warnings.push(format!(
                    "objects[{i}] ({}): non-finite pose or non-positive dimensions: left out",
                    object.class_name
                ));
                continue;
            };
            let instance_id = if object.instance_id.is_empty() {
                format!("{}_{i}", object.class_name)
            } else {
                object.instance_id.clone()
            };
            if nodes.iter().any(|n| n.instance_id == instance_id) {
                warnings.push(format!(
                    "objects[{i}]: instance {instance_id:?} twice: left out"
                ));
                continue;
            }
            track_ids.push((!object.instance_id.is_empty()).then(|| instance_id.clone()));
            nodes.push(Node {
                class_name,
                instance_id,
                pose: object.pose.clone(),
                size: object.dimensions.clone(),
                confidence: object.score,
                shape: Node3d::Object(shape),
            });
        }
        if self.config.object_tracks.is_active() {
            // The tracks see validated objects only: what was left out above stays out.
            nodes = self
                .tracks
                .update(track_ids.into_iter().zip(nodes).collect());
        }
        let mut stamps = vec![poses.header.stamp.clone()];
        if let Some(h) = hand {
            stamps.push(h.header.stamp.clone());
            let [x0, y0, x1, y1] = h.r#box.map(f64::from);
            let usable = [x0, y0, x1, y1, h.position.x, h.position.y, h.position.z]
                .iter()
                .all(|v| v.is_finite())
                && x1 > x0
                && y1 > y0;
            // `position_valid: false` is the detector saying "no hand": nothing to warn about.
            if h.position_valid && usable {
                nodes.push(Node {
                    class_name: self.config.hand_class.clone(),
                    instance_id: "hand_0".into(),
                    pose: Pose {
                        position: h.position.clone(),
                        orientation: Quaternion {
                            w: 1.0,
                            ..Quaternion::default()
                        },
                    },
                    size: Vector3::default(),
                    confidence: h.score,
                    shape: Node3d::Hand(HandShape {
                        observation: HandObservation {
                            image_box: [x0, y0, x1, y1],
                            depth: h.position.z,
                        },
                        position: [h.position.x, h.position.y, h.position.z],
                    }),
                });
            } else if h.position_valid {
                warnings.push(
                    "hand detection marked valid without a finite box and position: left out"
                        .into(),
                );
            }
        }
        let mut relations = Vec::new();
        let mut keys: BTreeSet<RelationKey> = BTreeSet::new();
        let mut hand_without_camera = false;
        for i in 0..nodes.len() {
            for j in i + 1..nodes.len() {
                let touching = match (&nodes[i].shape, &nodes[j].shape) {
                    (Node3d::Object(a), Node3d::Object(b)) => {
                        box_contact(a, b, self.config.touching_margin_m) != BoxContact::Apart
                    }
                    (Node3d::Hand(h), Node3d::Object(o)) | (Node3d::Object(o), Node3d::Hand(h)) => {
                        match (self.config.hand_test, &self.camera) {
                            (HandTest::PointToBox, _) => {
                                hand_near_box(h.position, o, self.config.hand_contact_distance_m)
                            }
                            (HandTest::Thesis, Some(camera)) => hand_touches(
                                &h.observation,
                                o,
                                camera,
                                self.config.hand_depth_threshold_m,
                            ),
                            (HandTest::Thesis, None) => {
                                hand_without_camera = true;
                                false
                            }
                        }
                    }
                    (Node3d::Hand(_), Node3d::Hand(_)) => false,
                };
                let relation = if touching {
                    "touching"
                } else if self.config.noconnection_edges {
                    "noconnection"
                } else {
                    continue;
                };
                for (s, t) in [(i, j), (j, i)] {
                    relations.push(Relation {
                        subject: s as u32,
                        object: t as u32,
                        relation_type: relation.into(),
                    });
                    keys.insert((
                        nodes[s].instance_id.clone(),
                        nodes[t].instance_id.clone(),
                        relation.into(),
                    ));
                }
            }
        }
        if hand_without_camera {
            warnings.push("no camera intrinsics yet: hand-object relations not tested".into());
        }
        if self.config.object_tracks.still_objects.is_some() {
            let moved = moved_by_hand(&nodes, &relations);
            self.tracks.mark_moved(|id| moved.contains(&id));
        }
        match self.config.keyframe_relations {
            KeyframeRelations::All => {}
            KeyframeRelations::Touching => keys.retain(|(_, _, r)| r == "touching"),
            KeyframeRelations::TouchingAndHand => {
                keys.retain(|(_, _, r)| r == "touching");
                if let Some(hand) = nodes.iter().find(|n| matches!(n.shape, Node3d::Hand(_))) {
                    keys.insert((hand.instance_id.clone(), String::new(), "in view".into()));
                }
            }
        }
        let keyframe = self.keyframes.update(keys);
        let objects = nodes
            .into_iter()
            .map(|n| SceneObject {
                class_name: n.class_name,
                instance_id: n.instance_id,
                pose: n.pose,
                box_size: n.size,
                confidence: n.confidence,
            })
            .collect();
        BuiltGraph {
            graph: SceneGraph {
                header: Header {
                    stamp: poses.header.stamp.clone(),
                    frame_id: poses.header.frame_id.clone(),
                },
                objects,
                relations,
                keyframe,
                source_stamps: stamps,
                recording_id: self.config.recording_id.clone(),
            },
            warnings,
        }
    }
}

/// The instance ids of the nodes something the hand moves touches: the hand's own contacts
/// and what they touch (a tool in the hand, a cup carried onto a box).
fn moved_by_hand<'a>(nodes: &'a [Node], relations: &[Relation]) -> Vec<&'a str> {
    let touches = |i: usize| {
        relations
            .iter()
            .filter(move |r| r.relation_type == "touching" && r.subject as usize == i)
            .map(|r| r.object as usize)
    };
    let mut moved: Vec<usize> = nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| matches!(n.shape, Node3d::Hand(_)))
        .flat_map(|(hand, _)| touches(hand))
        .collect();
    let held = moved.clone();
    for i in held {
        moved.extend(touches(i));
    }
    moved.sort_unstable();
    moved.dedup();
    moved
        .into_iter()
        .map(|i| nodes[i].instance_id.as_str())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use manigraph_msgs::ObjectPose;

    fn point(p: [f64; 3]) -> Point {
        Point {
            x: p[0],
            y: p[1],
            z: p[2],
        }
    }

    fn time(nanos: i64) -> Time {
        Time::from_nanos(nanos)
    }

    fn object(class: &str, id: &str, center: [f64; 3], side: f64) -> ObjectPose {
        ObjectPose {
            class_name: class.into(),
            instance_id: id.into(),
            pose: Pose {
                position: point(center),
                orientation: Quaternion {
                    w: 1.0,
                    ..Quaternion::default()
                },
            },
            dimensions: Vector3 {
                x: side,
                y: side,
                z: side,
            },
            projected_cuboid: Vec::new(),
            score: 0.9,
        }
    }

    /// A hand detection at the image centre, `z` metres from the camera.
    fn hand_at(z: f64) -> HandDetection {
        HandDetection {
            r#box: [300.0, 220.0, 340.0, 260.0],
            position: point([0.0, 0.0, z]),
            position_valid: true,
            score: 0.8,
            ..HandDetection::default()
        }
    }

    fn frame(k: i64, objects: Vec<ObjectPose>) -> ObjectPoseArray {
        ObjectPoseArray {
            header: Header {
                stamp: time(k * 33_000_000),
                frame_id: "camera_color_optical_frame".into(),
            },
            objects,
        }
    }

    fn builder(hold: usize) -> SceneGraphBuilder {
        let config = BuilderConfig {
            hold_frames: hold,
            class_map: [("sugar_box".to_owned(), "Box".to_owned())]
                .into_iter()
                .collect(),
            camera: Some(Intrinsics {
                fx: 600.0,
                fy: 600.0,
                cx: 320.0,
                cy: 240.0,
            }),
            ..BuilderConfig::default()
        };
        SceneGraphBuilder::new(config, Schema::maniac().expect("schema")).expect("valid")
    }

    #[test]
    fn relabels_relates_and_flags_keyframes() {
        let mut b = builder(2);
        let apart = frame(
            0,
            vec![
                object("sugar_box", "a", [0.0, 0.0, 1.0], 0.1),
                object("Bowl", "b", [0.3, 0.0, 1.0], 0.1),
            ],
        );
        let out = b.process(&apart, None);
        assert!(out.warnings.is_empty(), "{:?}", out.warnings);
        assert_eq!(out.graph.objects[0].class_name, "Box");
        assert!(out.graph.keyframe);
        assert_eq!(out.graph.relations.len(), 2);
        assert!(
            out.graph
                .relations
                .iter()
                .all(|r| r.relation_type == "noconnection")
        );
        // The scene graph converts for the model without error.
        let schema = Schema::maniac().expect("schema");
        manigraph_bridge_check(&out.graph, &schema);
        let touching = frame(
            1,
            vec![
                object("sugar_box", "a", [0.0, 0.0, 1.0], 0.1),
                object("Bowl", "b", [0.105, 0.0, 1.0], 0.1),
            ],
        );
        let first = b.process(&touching, None);
        assert!(!first.graph.keyframe, "a change must hold for 2 frames");
        assert!(
            first
                .graph
                .relations
                .iter()
                .all(|r| r.relation_type == "touching")
        );
        assert!(b.process(&touching, None).graph.keyframe);
    }

    #[test]
    fn object_tracks_keep_a_flickering_object_out_of_the_keyframes() {
        let scene = |with_bowl: bool| {
            let mut objects = vec![object("sugar_box", "a", [0.0, 0.0, 1.0], 0.1)];
            if with_bowl {
                objects.push(object("Bowl", "b", [0.3, 0.0, 1.0], 0.1));
            }
            objects
        };
        // The bowl missed for 3 frames in a row, twice.
        let seen = [
            true, true, false, false, false, true, true, false, false, false, true,
        ];
        let keyframes = |tracks: TrackConfig| {
            let mut b = builder(1);
            b.config.object_tracks = tracks;
            b.tracks = ObjectTracks::new(tracks);
            seen.iter()
                .enumerate()
                .filter(|(k, with_bowl)| {
                    b.process(&frame(*k as i64, scene(**with_bowl)), None)
                        .graph
                        .keyframe
                })
                .count()
        };
        // Every change of the node set is a keyframe without tracks (hold 1) ...
        assert_eq!(keyframes(TrackConfig::default()), 5);
        // ... and none is with a 3-frame hold: the bowl never leaves the graph.
        let hold = TrackConfig {
            max_missed_frames: 3,
            min_consecutive_frames: 1,
            still_objects: None,
        };
        assert_eq!(keyframes(hold), 1);
    }

    #[test]
    fn touching_keyframes_ignore_an_object_that_touches_nothing_but_not_the_hand() {
        let keyframes = |relations: KeyframeRelations| {
            let mut b = builder(1);
            b.config.keyframe_relations = relations;
            let box_alone = vec![object("sugar_box", "a", [0.0, 0.0, 1.0], 0.1)];
            let mut with_bowl = box_alone.clone();
            with_bowl.push(object("Bowl", "b", [0.3, 0.0, 1.0], 0.1));
            let mut bowl_touching = box_alone.clone();
            bowl_touching.push(object("Bowl", "b", [0.105, 0.0, 1.0], 0.1));
            // The hand in view far from both (at 0.5 m depth), then gone again.
            let hand = hand_at(0.5);
            let scenes = [
                box_alone,
                with_bowl,
                bowl_touching.clone(),
                bowl_touching.clone(),
            ];
            let mut flags: Vec<bool> = scenes
                .into_iter()
                .enumerate()
                .map(|(k, objects)| {
                    let hand = (k == 3).then_some(&hand);
                    b.process(&frame(k as i64, objects), hand).graph.keyframe
                })
                .collect();
            flags.push(b.process(&frame(4, bowl_touching), None).graph.keyframe);
            flags
        };
        assert_eq!(
            keyframes(KeyframeRelations::All),
            [true, true, true, true, true]
        );
        // The bowl's arrival is no event; its touching the box is.
        assert_eq!(
            keyframes(KeyframeRelations::Touching),
            [true, false, true, false, false]
        );
        // The hand coming into view and leaving it are.
        assert_eq!(
            keyframes(KeyframeRelations::TouchingAndHand),
            [true, false, true, true, true]
        );
    }

    /// What the predictor does with a built graph: every class and relation resolves.
    fn manigraph_bridge_check(graph: &SceneGraph, schema: &Schema) {
        for o in &graph.objects {
            assert!(
                schema.objects.resolve(&o.class_name).is_ok(),
                "{}",
                o.class_name
            );
        }
        for r in &graph.relations {
            assert!(schema.relations.resolve(&r.relation_type).is_ok());
        }
    }

    #[test]
    fn still_objects_are_held_longer_than_what_the_hand_moves() {
        let mut b = builder(1);
        let tracks = TrackConfig {
            max_missed_frames: 1,
            min_consecutive_frames: 1,
            still_objects: Some(crate::tracks::StillHold {
                max_missed_frames: 3,
                min_detections: 2,
            }),
        };
        b.config.object_tracks = tracks;
        b.tracks = ObjectTracks::new(tracks);
        // The hand on the cup, a spoon touching the cup, a bowl apart.
        let scene = vec![
            object("Cup", "cup", [0.0, 0.0, 1.0], 0.1),
            object("Spoon", "spoon", [0.105, 0.0, 1.0], 0.1),
            object("Bowl", "bowl", [0.4, 0.0, 1.0], 0.1),
        ];
        let hand = hand_at(0.96);
        let classes: Vec<Vec<String>> = (0..7)
            .map(|k| {
                // Seen twice, then missed by the networks.
                let objects = if k < 2 { scene.clone() } else { Vec::new() };
                b.process(&frame(k, objects), Some(&hand))
                    .graph
                    .objects
                    .into_iter()
                    .map(|o| o.class_name)
                    .collect()
            })
            .collect();
        let names = |n: &[&str]| n.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
        let all = names(&["Cup", "Spoon", "Bowl", "Hand"]);
        // The cup (the hand's) and the spoon (touching it) are held one frame, the bowl
        // (touched by nothing the hand moves) three.
        assert_eq!(
            classes,
            [
                all.clone(),
                all.clone(),
                all,
                names(&["Bowl", "Hand"]),
                names(&["Bowl", "Hand"]),
                names(&["Hand"]),
                names(&["Hand"]),
            ]
        );
    }

    #[test]
    fn the_hand_touches_what_it_covers_at_its_depth() {
        let mut b = builder(1);
        let objects = frame(
            0,
            vec![
                object("Cup", "cup", [0.0, 0.0, 1.0], 0.1),
                object("Bowl", "bowl", [0.3, 0.0, 1.0], 0.1),
            ],
        );
        let hand = hand_at(0.96);
        let out = b.process(&objects, Some(&hand));
        assert_eq!(out.graph.objects.len(), 3);
        assert_eq!(out.graph.objects[2].class_name, "Hand");
        let touching: Vec<(u32, u32)> = out
            .graph
            .relations
            .iter()
            .filter(|r| r.relation_type == "touching")
            .map(|r| (r.subject, r.object))
            .collect();
        assert_eq!(touching, [(0, 2), (2, 0)]);
        assert_eq!(out.graph.source_stamps.len(), 2);
    }

    #[test]
    fn bad_detections_are_left_out_with_a_named_reason() {
        let mut b = builder(1);
        let mut nan = object("Cup", "cup", [0.0, 0.0, 1.0], 0.1);
        nan.pose.position.x = f64::NAN;
        let objects = frame(
            0,
            vec![
                object("spaceship", "s", [0.0, 0.0, 1.0], 0.1),
                nan,
                object("Bowl", "b", [0.3, 0.0, 1.0], 0.1),
            ],
        );
        let out = b.process(&objects, None);
        assert_eq!(out.graph.objects.len(), 1);
        assert!(out.warnings[0].contains("spaceship"), "{:?}", out.warnings);
        assert!(out.warnings[1].contains("objects[1]") && out.warnings[1].contains("non-finite"));
        let bad = BuilderConfig {
            class_map: [("a".to_owned(), "Spaceship".to_owned())]
                .into_iter()
                .collect(),
            ..BuilderConfig::default()
        };
        let error = SceneGraphBuilder::new(bad, Schema::maniac().expect("schema"))
            .err()
            .expect("unknown target")
            .to_string();
        assert!(error.contains("Spaceship"), "{error}");
    }
}
