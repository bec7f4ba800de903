//! Bimanual Actions (Bimacs) recordings: per-frame graphs from `3d_objects` +
//! `spatial_relations`, per-hand labels from the ground-truth segments.
//!
//! Two variants are read: the original KIT format (millimetres, bare action ids) and the
//! ZED variant in `../shared/datasets/bimacs_zed` (metres, `[action, object, instance]`
//! segments, names with spaces and the `bottel` misspelling).

use std::path::{Path, PathBuf};

use manigraph_core::window::LabelledSequence;
use manigraph_core::{
    ActionId, ClassId, OrientedBox, RelationSet, SceneGraph, SceneObject, Schema,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{DatasetError, Result, file_name, parse_json, read_to_string, sorted_subdirs};

/// Which dialect of the format a folder holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BimacsVariant {
    /// KIT's release: boxes in millimetres, ground-truth segments are bare action ids.
    Original,
    /// The ZED recording: boxes in metres, segments are `[action, object, instance]`.
    Zed,
}

impl BimacsVariant {
    /// Factor from the file's length unit to metres.
    pub fn metres_per_unit(self) -> f64 {
        match self {
            BimacsVariant::Original => 0.001,
            BimacsVariant::Zed => 1.0,
        }
    }
}

impl std::str::FromStr for BimacsVariant {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "original" => Ok(Self::Original),
            "zed" => Ok(Self::Zed),
            other => Err(format!("unknown Bimacs variant {other:?} (original, zed)")),
        }
    }
}

/// Where the derived data and the ground truth are, and in which variant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BimacsLayout {
    /// Holds `subject_<s>/task_.../take_<n>/{3d_objects,spatial_relations}/`.
    pub derived: PathBuf,
    /// Holds `subject_<s>/task_.../take_<n>.json`.
    pub ground_truth: PathBuf,
    pub variant: BimacsVariant,
}

impl BimacsLayout {
    /// Finds the two folders under `root`: `zed_derived_data` + `zed_data_ground_truth`
    /// (ZED variant), or a `*derived_data*` and a `*ground_truth*` folder (original).
    pub fn detect(root: &Path) -> Result<Self> {
        if !root.is_dir() {
            return Err(DatasetError::layout(root, "Bimacs root folder not found"));
        }
        let (derived, ground_truth) = (
            root.join("zed_derived_data"),
            root.join("zed_data_ground_truth"),
        );
        if derived.is_dir() && ground_truth.is_dir() {
            return Ok(Self {
                derived,
                ground_truth,
                variant: BimacsVariant::Zed,
            });
        }
        let dirs = sorted_subdirs(root)?;
        let find = |needle: &str| dirs.iter().find(|d| file_name(d).contains(needle)).cloned();
        match (find("derived_data"), find("ground_truth")) {
            (Some(derived), Some(ground_truth)) => Ok(Self {
                derived,
                ground_truth,
                variant: BimacsVariant::Original,
            }),
            _ => Err(DatasetError::layout(
                root,
                "expected a derived-data folder (e.g. zed_derived_data) and a ground-truth folder (e.g. zed_data_ground_truth)",
            )),
        }
    }
}

/// Which hand a label sequence belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Hand {
    Right,
    Left,
}

impl Hand {
    pub const BOTH: [Hand; 2] = [Hand::Right, Hand::Left];

    /// The key used in ground-truth files and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Hand::Right => "right_hand",
            Hand::Left => "left_hand",
        }
    }
}

/// Ground-truth segments of one hand: `actions[i]` covers `boundaries[i] <= k < boundaries[i+1]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segments {
    pub boundaries: Vec<u64>,
    pub actions: Vec<Option<ActionId>>,
}

impl Segments {
    /// The action at frame `k`; `None` for `null` segments and frames past the last boundary.
    pub fn label_at(&self, k: u64) -> Option<ActionId> {
        let i = self.boundaries.partition_point(|&b| b <= k);
        if i == 0 || i >= self.boundaries.len() {
            return None;
        }
        self.actions[i - 1]
    }
}

/// One take: frame graphs as recorded (the right hand's view) and both hands' labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub subject: u32,
    pub task: String,
    pub take: u32,
    pub dir: PathBuf,
    /// In frame-number order; `frames[i].frames[0]` is the frame number.
    pub frames: Vec<SceneGraph>,
    pub right_hand: Vec<Option<ActionId>>,
    pub left_hand: Vec<Option<ActionId>>,
}

impl Recording {
    /// `subject_<s>/<task>/take_<n>`: the graphs' sequence id.
    pub fn id(&self) -> String {
        format!("subject_{}/{}/take_{}", self.subject, self.task, self.take)
    }

    pub fn labels(&self, hand: Hand) -> &[Option<ActionId>] {
        match hand {
            Hand::Right => &self.right_hand,
            Hand::Left => &self.left_hand,
        }
    }

    /// The labelled sequence of one hand; the left hand sees the mirrored scene (hands and
    /// left of / right of swapped), so one model serves both hands.
    pub fn sequence(&self, hand: Hand, schema: &Schema) -> LabelledSequence {
        let graphs = match hand {
            Hand::Right => self.frames.clone(),
            Hand::Left => self.frames.iter().map(|g| g.mirrored(schema)).collect(),
        };
        LabelledSequence {
            id: format!("{}#{}", self.id(), hand.as_str()),
            graphs,
            labels: self.labels(hand).to_vec(),
        }
    }
}

/// One leave-one-subject-out fold, as indices into [`BimacsDataset::recordings`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fold {
    pub test_subject: u32,
    pub train: Vec<usize>,
    /// The validation take of every training subject (held out of training).
    pub validation: Vec<usize>,
    pub test: Vec<usize>,
}

/// All recordings under one layout.
#[derive(Debug, Clone)]
pub struct BimacsDataset {
    pub schema: Schema,
    pub layout: BimacsLayout,
    /// Sorted by subject, task, take.
    pub recordings: Vec<Recording>,
}

impl BimacsDataset {
    /// Detects the layout under `root` and loads every take.
    pub fn load(root: &Path) -> Result<Self> {
        Self::load_layout(BimacsLayout::detect(root)?)
    }

    pub fn load_layout(layout: BimacsLayout) -> Result<Self> {
        let schema = Schema::bimacs()
            .map_err(|e| DatasetError::layout(&layout.derived, format!("built-in schema: {e}")))?;
        let mut takes = Vec::new();
        for subject_dir in sorted_subdirs(&layout.derived)? {
            let subject = numbered(&subject_dir, "subject_")?;
            for task_dir in sorted_subdirs(&subject_dir)? {
                let task = file_name(&task_dir);
                if !task.starts_with("task_") {
                    return Err(DatasetError::layout(
                        &task_dir,
                        "task folders are named task_<t>_<k|w>_<name>",
                    ));
                }
                for take_dir in sorted_subdirs(&task_dir)? {
                    let take = numbered(&take_dir, "take_")?;
                    takes.push((subject, task.clone(), take, take_dir));
                }
            }
        }
        if takes.is_empty() {
            return Err(DatasetError::layout(
                &layout.derived,
                "no subject_*/task_*/take_* folders",
            ));
        }
        takes.sort_by_key(|(s, t, k, _)| (*s, t.clone(), *k));
        let mut recordings = Vec::with_capacity(takes.len());
        for (subject, task, take, dir) in takes {
            let gt_path = layout
                .ground_truth
                .join(format!("subject_{subject}"))
                .join(&task)
                .join(format!("take_{take}.json"));
            recordings.push(load_recording(
                &schema,
                layout.variant,
                subject,
                task,
                take,
                dir,
                &gt_path,
            )?);
        }
        Ok(Self {
            schema,
            layout,
            recordings,
        })
    }

    /// The subjects present, ascending.
    pub fn subjects(&self) -> Vec<u32> {
        let mut s: Vec<u32> = self.recordings.iter().map(|r| r.subject).collect();
        s.dedup();
        s
    }

    /// Leave-one-subject-out folds; `validation_take` of each training subject is held out.
    pub fn leave_one_subject_out(&self, validation_take: u32) -> Vec<Fold> {
        self.subjects()
            .into_iter()
            .map(|test_subject| {
                let mut fold = Fold {
                    test_subject,
                    train: vec![],
                    validation: vec![],
                    test: vec![],
                };
                for (i, r) in self.recordings.iter().enumerate() {
                    if r.subject == test_subject {
                        fold.test.push(i);
                    } else if r.take == validation_take {
                        fold.validation.push(i);
                    } else {
                        fold.train.push(i);
                    }
                }
                fold
            })
            .collect()
    }
}

fn numbered(dir: &Path, prefix: &str) -> Result<u32> {
    let name = file_name(dir);
    name.strip_prefix(prefix)
        .and_then(|n| n.parse().ok())
        .ok_or_else(|| {
            DatasetError::layout(dir, format!("expected a folder named {prefix}<number>"))
        })
}

#[derive(Deserialize)]
struct RawBox {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    z0: f64,
    z1: f64,
}

#[derive(Deserialize)]
struct RawObject {
    bounding_box: RawBox,
    #[serde(default)]
    past_bounding_box: Option<RawBox>,
    #[serde(default)]
    certainty: Option<f64>,
    class_index: i64,
    class_name: String,
    instance_name: String,
}

#[derive(Deserialize)]
struct RawRelation {
    object_index: usize,
    relation_name: String,
    subject_index: usize,
}

#[derive(Deserialize)]
struct RawGroundTruth {
    right_hand: Vec<Value>,
    left_hand: Vec<Value>,
}

fn to_box(b: &RawBox, scale: f64) -> OrientedBox {
    OrientedBox::from_min_max(
        [b.x0 * scale, b.y0 * scale, b.z0 * scale],
        [b.x1 * scale, b.y1 * scale, b.z1 * scale],
    )
}

/// Parses one frame (`3d_objects` + `spatial_relations` texts) into a graph.
pub fn parse_frame(
    schema: &Schema,
    variant: BimacsVariant,
    sequence: &str,
    frame: i64,
    objects: (&Path, &str),
    relations: (&Path, &str),
) -> Result<SceneGraph> {
    let (objects_path, objects_text) = objects;
    let (relations_path, relations_text) = relations;
    let raw_objects: Vec<RawObject> = parse_json(objects_path, objects_text)?;
    let raw_relations: Vec<RawRelation> = parse_json(relations_path, relations_text)?;
    let scale = variant.metres_per_unit();
    let mut graph = SceneGraph::new(sequence, frame);
    for (i, o) in raw_objects.iter().enumerate() {
        let class = schema.objects.resolve(&o.class_name).map_err(|e| {
            DatasetError::json(objects_path, format!("[{i}].class_name"), e.to_string())
        })?;
        if o.class_index != class as i64 {
            return Err(DatasetError::json(
                objects_path,
                format!("[{i}].class_index"),
                format!(
                    "class_index {} disagrees with class_name {:?} (id {class})",
                    o.class_index, o.class_name
                ),
            ));
        }
        let coordinates = [&o.bounding_box]
            .into_iter()
            .chain(o.past_bounding_box.as_ref())
            .flat_map(|b| [b.x0, b.x1, b.y0, b.y1, b.z0, b.z1]);
        if coordinates.into_iter().any(|v| !v.is_finite()) {
            return Err(DatasetError::json(
                objects_path,
                format!("[{i}].bounding_box"),
                "non-finite coordinate",
            ));
        }
        if graph.objects.iter().any(|p| p.instance == o.instance_name) {
            return Err(DatasetError::json(
                objects_path,
                format!("[{i}].instance_name"),
                format!("instance {:?} appears twice in the frame", o.instance_name),
            ));
        }
        let mut object = SceneObject::new(&o.instance_name, class as ClassId);
        let bbox = to_box(&o.bounding_box, scale);
        object.position = Some(bbox.center);
        object.bbox = Some(bbox);
        object.past_bbox = o.past_bounding_box.as_ref().map(|b| to_box(b, scale));
        object.confidence = o.certainty;
        graph.objects.push(object);
    }
    for (k, r) in raw_relations.iter().enumerate() {
        for (field, index) in [
            ("subject_index", r.subject_index),
            ("object_index", r.object_index),
        ] {
            if index >= graph.objects.len() {
                return Err(DatasetError::json(
                    relations_path,
                    format!("[{k}].{field}"),
                    format!(
                        "index {index} out of range: the frame has {} objects",
                        graph.objects.len()
                    ),
                ));
            }
        }
        if r.subject_index == r.object_index {
            return Err(DatasetError::json(
                relations_path,
                format!("[{k}]"),
                "relation of an object to itself",
            ));
        }
        let relation = schema.relations.resolve(&r.relation_name).map_err(|e| {
            DatasetError::json(
                relations_path,
                format!("[{k}].relation_name"),
                e.to_string(),
            )
        })?;
        if relation == usize::from(schema.temporal_relation) {
            return Err(DatasetError::json(
                relations_path,
                format!("[{k}].relation_name"),
                "temporal relations only exist between frames",
            ));
        }
        // Every relation of a pair is kept: the edge feature is multi-hot.
        graph.add_relation(
            r.subject_index,
            r.object_index,
            RelationSet::single(relation as u8),
        );
    }
    Ok(graph)
}

/// Parses a ground-truth file (both variants' segment forms are accepted).
pub fn parse_ground_truth(
    path: &Path,
    text: &str,
    schema: &Schema,
) -> Result<(Segments, Segments)> {
    let raw: RawGroundTruth = parse_json(path, text)?;
    let right = parse_segments(path, Hand::Right, &raw.right_hand, schema)?;
    let left = parse_segments(path, Hand::Left, &raw.left_hand, schema)?;
    Ok((right, left))
}

fn parse_segments(path: &Path, hand: Hand, values: &[Value], schema: &Schema) -> Result<Segments> {
    let key = hand.as_str();
    if values.len().is_multiple_of(2) {
        return Err(DatasetError::json(
            path,
            key,
            format!(
                "expected an odd-length list [f0, a0, f1, ..., fn], got {} entries",
                values.len()
            ),
        ));
    }
    let mut segments = Segments {
        boundaries: Vec::new(),
        actions: Vec::new(),
    };
    for (i, v) in values.iter().enumerate() {
        let at = format!("{key}[{i}]");
        if i % 2 == 0 {
            let frame = v.as_u64().ok_or_else(|| {
                DatasetError::json(path, &at, format!("frame number expected, got {v}"))
            })?;
            if segments.boundaries.last().is_some_and(|&last| frame < last) {
                return Err(DatasetError::json(
                    path,
                    &at,
                    "segment boundaries must not decrease",
                ));
            }
            segments.boundaries.push(frame);
        } else {
            // Original: a bare id or null. ZED: [action, object class, instance] or [0, null, null].
            let action = match v {
                Value::Array(items) => items.first().unwrap_or(&Value::Null),
                other => other,
            };
            let label = match action {
                Value::Null => None,
                a => {
                    let id = a.as_u64().ok_or_else(|| {
                        DatasetError::json(path, &at, format!("action id expected, got {a}"))
                    })?;
                    schema
                        .actions
                        .name(id as usize)
                        .map_err(|e| DatasetError::json(path, &at, e.to_string()))?;
                    Some(id as ActionId)
                }
            };
            segments.actions.push(label);
        }
    }
    Ok(segments)
}

fn load_recording(
    schema: &Schema,
    variant: BimacsVariant,
    subject: u32,
    task: String,
    take: u32,
    dir: PathBuf,
    gt_path: &Path,
) -> Result<Recording> {
    let objects_dir = dir.join("3d_objects");
    let relations_dir = dir.join("spatial_relations");
    for d in [&objects_dir, &relations_dir] {
        if !d.is_dir() {
            return Err(DatasetError::layout(d, "missing per-frame folder"));
        }
    }
    let mut frame_numbers = Vec::new();
    let entries = std::fs::read_dir(&objects_dir).map_err(|e| DatasetError::io(&objects_dir, e))?;
    for entry in entries {
        let path = entry.map_err(|e| DatasetError::io(&objects_dir, e))?.path();
        let name = file_name(&path);
        let number = name
            .strip_prefix("frame_")
            .and_then(|n| n.strip_suffix(".json"))
            .and_then(|n| n.parse::<u64>().ok())
            .ok_or_else(|| DatasetError::layout(&path, "expected frame_<i>.json"))?;
        frame_numbers.push(number);
    }
    frame_numbers.sort_unstable();
    let sequence = format!("subject_{subject}/{task}/take_{take}");
    let frames = frame_numbers
        .par_iter()
        .map(|&k| {
            let name = format!("frame_{k}.json");
            let objects_path = objects_dir.join(&name);
            let relations_path = relations_dir.join(&name);
            let objects_text = read_to_string(&objects_path)?;
            let relations_text = read_to_string(&relations_path)?;
            parse_frame(
                schema,
                variant,
                &sequence,
                k as i64,
                (&objects_path, &objects_text),
                (&relations_path, &relations_text),
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let (right, left) = parse_ground_truth(gt_path, &read_to_string(gt_path)?, schema)?;
    let labels = |s: &Segments| frame_numbers.iter().map(|&k| s.label_at(k)).collect();
    Ok(Recording {
        subject,
        task,
        take,
        dir,
        right_hand: labels(&right),
        left_hand: labels(&left),
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema() -> Schema {
        Schema::bimacs().expect("schema")
    }

    #[test]
    fn segments_cover_half_open_ranges_and_skip_null() {
        let s = schema();
        let text = r#"{"right_hand": [0, 0, 500, 5, 1015], "left_hand": [0, null, 3, [7, 1, "knife_1"], 9]}"#;
        let (right, left) = parse_ground_truth(Path::new("gt.json"), text, &s).expect("parse");
        assert_eq!(right.label_at(0), Some(0));
        assert_eq!(right.label_at(499), Some(0));
        assert_eq!(right.label_at(500), Some(5));
        assert_eq!(right.label_at(1014), Some(5));
        assert_eq!(right.label_at(1015), None);
        assert_eq!(left.label_at(2), None);
        assert_eq!(left.label_at(3), Some(7));
    }

    #[test]
    fn ground_truth_errors_name_the_json_path() {
        let s = schema();
        let e = parse_ground_truth(
            Path::new("gt.json"),
            r#"{"right_hand": [0, 99, 5], "left_hand": [0]}"#,
            &s,
        )
        .expect_err("bad action");
        assert!(
            e.to_string()
                .starts_with("gt.json: at JSON path right_hand[1]:"),
            "{e}"
        );
        let e = parse_ground_truth(
            Path::new("gt.json"),
            r#"{"right_hand": [0, 1], "left_hand": [0]}"#,
            &s,
        )
        .expect_err("even length");
        assert!(e.to_string().contains("right_hand"), "{e}");
        let e = parse_ground_truth(Path::new("gt.json"), r#"{"right_hand": [0]}"#, &s)
            .expect_err("missing hand");
        assert!(e.to_string().contains("left_hand"), "{e}");
    }

    const OBJECTS: &str = r#"[
      {"bounding_box": {"x0": 100, "x1": 200, "y0": 0, "y1": 50, "z0": 1000, "z1": 1100},
       "certainty": 0.9, "class_index": 6, "class_name": "bottle", "colour": [0,0,0], "instance_name": "bottle_1"},
      {"bounding_box": {"x0": -10, "x1": 10, "y0": 0, "y1": 50, "z0": 1000, "z1": 1100},
       "class_index": 15, "class_name": "right_hand", "instance_name": "right_hand_1"}]"#;
    const RELATIONS: &str = r#"[
      {"object_index": 1, "relation_name": "left of", "subject_index": 0},
      {"object_index": 1, "relation_name": "contact", "subject_index": 0},
      {"object_index": 0, "relation_name": "right of", "subject_index": 1}]"#;

    fn frame(objects: &str, relations: &str) -> Result<SceneGraph> {
        parse_frame(
            &schema(),
            BimacsVariant::Original,
            "s/t/take_0",
            3,
            (Path::new("3d_objects/frame_3.json"), objects),
            (Path::new("spatial_relations/frame_3.json"), relations),
        )
    }

    #[test]
    fn frame_keeps_every_relation_of_a_pair_and_converts_millimetres() {
        let g = frame(OBJECTS, RELATIONS).expect("parse");
        assert_eq!(g.frames, vec![3]);
        assert_eq!(g.objects[0].class, 6);
        let b = g.objects[0].bbox.expect("box");
        assert!((b.center[0] - 0.15).abs() < 1e-12 && (b.half_extents[2] - 0.05).abs() < 1e-12);
        assert_eq!(g.relations.len(), 2);
        assert_eq!(g.relations[0].types, RelationSet::single(0).with(3));
        assert_eq!((g.relations[1].source, g.relations[1].target), (1, 0));
    }

    #[test]
    fn frame_errors_name_file_and_json_path() {
        let e = frame(
            &OBJECTS.replace("\"bottle\"", "\"bottle rocket\""),
            RELATIONS,
        )
        .expect_err("class");
        assert!(
            e.to_string()
                .starts_with("3d_objects/frame_3.json: at JSON path [0].class_name"),
            "{e}"
        );
        let e = frame(
            OBJECTS,
            &RELATIONS.replace("\"object_index\": 0", "\"object_index\": 7"),
        )
        .expect_err("index");
        assert!(e.to_string().contains("[2].object_index"), "{e}");
        let e =
            frame(&OBJECTS.replace("\"x0\": 100", "\"x0\": \"a\""), RELATIONS).expect_err("type");
        assert!(e.to_string().contains("[0].bounding_box.x0"), "{e}");
        let e = frame(
            &OBJECTS.replace("\"class_index\": 6", "\"class_index\": 5"),
            RELATIONS,
        )
        .expect_err("mismatch");
        assert!(e.to_string().contains("[0].class_index"), "{e}");
    }
}
