//! The MANIAC keyframe graphs (custom GraphML) with the fixed folder split.
//!
//! Layout: `<root>/{training,validation,test}/<ACTION>_SECs/<Action>_<NN>/GraphML.xml`
//! (+ `SEC.dat`). Nodes are segments; `<ReplaceObject>` names their object class, `null`
//! segments are dropped with their edges, and a keyframe left without edges is dropped.
//! Each listed pair becomes an edge in both directions.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use manigraph_core::window::LabelledSequence;
use manigraph_core::{ActionId, ClassId, RelationSet, SceneGraph, SceneObject, Schema};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{DatasetError, Result, file_name, read_to_string, sorted_subdirs};
use crate::sec::{Sec, parse_sec};

/// The fixed MANIAC split (demonstrations 01-10, 11-13, 14-15 of every action).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Training,
    Validation,
    Test,
}

impl Split {
    pub const ALL: [Split; 3] = [Split::Training, Split::Validation, Split::Test];

    /// The folder name, also used in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Training => "training",
            Split::Validation => "validation",
            Split::Test => "test",
        }
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Split {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "training" | "train" => Ok(Split::Training),
            "validation" | "val" => Ok(Split::Validation),
            "test" => Ok(Split::Test),
            other => Err(format!(
                "unknown split {other:?} (training, validation, test)"
            )),
        }
    }
}

/// One demonstration: its keyframe graphs in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    pub split: Split,
    pub action: ActionId,
    /// Folder name, e.g. `Chopping_01`; also the graphs' sequence id.
    pub name: String,
    pub dir: PathBuf,
    pub keyframes: Vec<SceneGraph>,
    /// Keyframe ids dropped because no edge was left after removing `null` segments.
    pub dropped_keyframes: Vec<i64>,
    /// The semantic event chain, where the demonstration has a `SEC.dat`.
    pub sec: Option<Sec>,
    /// Inconsistencies in the files that were resolved rather than rejected.
    pub warnings: Vec<String>,
}

/// The whole dataset.
#[derive(Debug, Clone)]
pub struct ManiacDataset {
    pub schema: Schema,
    pub root: PathBuf,
    /// Sorted by split, action folder, demonstration folder.
    pub demonstrations: Vec<Demonstration>,
}

impl ManiacDataset {
    /// Loads every demonstration under `root` (files are parsed in parallel).
    pub fn load(root: &Path) -> Result<Self> {
        let schema = Schema::maniac()
            .map_err(|e| DatasetError::layout(root, format!("built-in schema: {e}")))?;
        if !root.is_dir() {
            return Err(DatasetError::layout(root, "MANIAC root folder not found"));
        }
        let mut jobs = Vec::new();
        for split in Split::ALL {
            let split_dir = root.join(split.as_str());
            if !split_dir.is_dir() {
                return Err(DatasetError::layout(
                    &split_dir,
                    format!("missing {split} folder (expected training/, validation/, test/)"),
                ));
            }
            for action_dir in sorted_subdirs(&split_dir)? {
                let folder = file_name(&action_dir);
                let action_name = folder.strip_suffix("_SECs").ok_or_else(|| {
                    DatasetError::layout(&action_dir, "action folders are named <ACTION>_SECs")
                })?;
                let action = schema
                    .actions
                    .resolve(action_name)
                    .map_err(|e| DatasetError::layout(&action_dir, e.to_string()))?
                    as ActionId;
                for demo_dir in sorted_subdirs(&action_dir)? {
                    jobs.push((split, action, demo_dir));
                }
            }
        }
        let demonstrations = jobs
            .into_par_iter()
            .map(|(split, action, dir)| load_demonstration(&schema, split, action, dir))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            schema,
            root: root.to_owned(),
            demonstrations,
        })
    }

    pub fn demonstrations(&self, split: Split) -> impl Iterator<Item = &Demonstration> {
        self.demonstrations.iter().filter(move |d| d.split == split)
    }

    /// One labelled sequence per demonstration of the split (what demo-bounded windows use).
    pub fn sequences(&self, split: Split) -> Vec<LabelledSequence> {
        self.demonstrations(split)
            .map(|d| LabelledSequence {
                id: d.name.clone(),
                graphs: d.keyframes.clone(),
                labels: vec![Some(d.action); d.keyframes.len()],
            })
            .collect()
    }

    /// Thesis-compatible sequences: all demonstrations of one action in the split joined
    /// end to end (the thesis's windows run across them). For comparison only.
    pub fn thesis_sequences(&self, split: Split) -> Vec<LabelledSequence> {
        let mut by_action: Vec<LabelledSequence> = Vec::new();
        for d in self.demonstrations(split) {
            let name = self
                .schema
                .actions
                .name(d.action.into())
                .unwrap_or("?")
                .to_owned();
            let entry = match by_action.iter_mut().find(|s| s.id == name) {
                Some(s) => s,
                None => {
                    by_action.push(LabelledSequence {
                        id: name,
                        graphs: Vec::new(),
                        labels: Vec::new(),
                    });
                    by_action.last_mut().expect("just pushed")
                }
            };
            entry.graphs.extend(d.keyframes.iter().cloned());
            entry
                .labels
                .extend(std::iter::repeat_n(Some(d.action), d.keyframes.len()));
        }
        by_action
    }
}

fn load_demonstration(
    schema: &Schema,
    split: Split,
    action: ActionId,
    dir: PathBuf,
) -> Result<Demonstration> {
    let name = file_name(&dir);
    let graphml = dir.join("GraphML.xml");
    let text = read_to_string(&graphml)?;
    let parsed = parse_graphml(&graphml, &text, schema, &name)?;
    let sec_path = dir.join("SEC.dat");
    let sec = if sec_path.exists() {
        Some(parse_sec(&sec_path, &read_to_string(&sec_path)?)?)
    } else {
        None
    };
    Ok(Demonstration {
        split,
        action,
        name,
        dir,
        keyframes: parsed.keyframes,
        dropped_keyframes: parsed.dropped_keyframes,
        sec,
        warnings: parsed.warnings,
    })
}

fn required_attribute<'a>(
    node: roxmltree::Node<'a, '_>,
    name: &str,
    error_at: &dyn Fn(roxmltree::Node, String) -> DatasetError,
) -> Result<&'a str> {
    node.attribute(name)
        .ok_or_else(|| error_at(node, format!("missing attribute {name:?}")))
}

/// The keyframes of one GraphML file.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedGraphml {
    pub keyframes: Vec<SceneGraph>,
    pub dropped_keyframes: Vec<i64>,
    /// Inconsistencies that were resolved rather than rejected.
    pub warnings: Vec<String>,
}

/// Parses MANIAC's GraphML text; `path` is only used in error messages.
pub fn parse_graphml(
    path: &Path,
    text: &str,
    schema: &Schema,
    sequence: &str,
) -> Result<ParsedGraphml> {
    let doc = roxmltree::Document::parse(text).map_err(|source| DatasetError::Xml {
        path: path.to_owned(),
        source,
    })?;
    let error_at = |node: roxmltree::Node, message: String| {
        let pos = doc.text_pos_at(node.range().start);
        DatasetError::Element {
            path: path.to_owned(),
            line: pos.row,
            column: pos.col,
            element: node.tag_name().name().to_owned(),
            message,
        }
    };
    let root = doc.root_element();
    if root.tag_name().name() != "GraphML" {
        return Err(error_at(root, "expected the root element <GraphML>".into()));
    }

    let mut warnings = Vec::new();
    // Segment id -> object class; None for `null` segments.
    let mut classes: HashMap<&str, Option<ClassId>> = HashMap::new();
    let null_class = schema.objects.resolve("null").ok();
    let replace = root
        .children()
        .find(|n| n.has_tag_name("ReplaceObject"))
        .ok_or_else(|| error_at(root, "missing <ReplaceObject> table".into()))?;
    for object in replace.children().filter(|n| n.has_tag_name("Object")) {
        let id = required_attribute(object, "id", &error_at)?;
        let name = required_attribute(object, "obj", &error_at)?;
        let class = schema
            .objects
            .resolve(name)
            .map_err(|e| error_at(object, e.to_string()))?;
        let class = (Some(class) != null_class).then_some(class as ClassId);
        // Two files list a segment twice (Chopping_08: 22 as Hand then Arm); the later entry
        // wins, as in the thesis's dict-based reader, and the conflict is reported.
        if let Some(previous) = classes.insert(id, class)
            && previous != class
        {
            let pos = doc.text_pos_at(object.range().start);
            warnings.push(format!(
                "{}:{}: segment {id:?} listed again as {name:?}; the later entry is used",
                path.display(),
                pos.row
            ));
        }
    }

    let mut keyframes = Vec::new();
    let mut dropped_keyframes = Vec::new();
    for keyframe in root.children().filter(|n| n.has_tag_name("KeyFrame")) {
        let frame_text = required_attribute(keyframe, "ID", &error_at)?;
        let frame: i64 = frame_text
            .trim()
            .parse()
            .map_err(|_| error_at(keyframe, format!("ID {frame_text:?} is not an integer")))?;
        let mut graph = SceneGraph::new(sequence, frame);
        // Segment id -> node index, or None for a dropped `null` segment.
        let mut index_of: HashMap<&str, Option<usize>> = HashMap::new();
        for node in keyframe.children().filter(|n| n.has_tag_name("Node")) {
            let id = required_attribute(node, "id", &error_at)?;
            let class = *classes.get(id).ok_or_else(|| {
                error_at(node, format!("segment id {id:?} is not in <ReplaceObject>"))
            })?;
            let index = match class {
                Some(class) => {
                    let mut position = [0.0; 3];
                    for (axis, key) in ["pos_X", "pos_Y", "pos_Z"].iter().enumerate() {
                        let raw = required_attribute(node, key, &error_at)?;
                        position[axis] = raw
                            .trim()
                            .parse::<f64>()
                            .ok()
                            .filter(|v| v.is_finite())
                            .ok_or_else(|| {
                            error_at(node, format!("{key}={raw:?} is not a finite number"))
                        })?;
                    }
                    let mut object = SceneObject::new(id, class);
                    object.position = Some(position);
                    graph.objects.push(object);
                    Some(graph.objects.len() - 1)
                }
                None => None,
            };
            if index_of.insert(id, index).is_some() {
                return Err(error_at(
                    node,
                    format!("node id {id:?} appears twice in keyframe {frame}"),
                ));
            }
        }
        for edge in keyframe.children().filter(|n| n.has_tag_name("Edge")) {
            let endpoint = |key: &str| -> Result<Option<usize>> {
                let id = required_attribute(edge, key, &error_at)?;
                index_of.get(id).copied().ok_or_else(|| {
                    error_at(
                        edge,
                        format!("{key} {id:?} is not a node of keyframe {frame}"),
                    )
                })
            };
            let (source, target) = (endpoint("source")?, endpoint("target")?);
            let relation_name = required_attribute(edge, "relation", &error_at)?;
            let relation = schema
                .relations
                .resolve(relation_name)
                .map_err(|e| error_at(edge, e.to_string()))?;
            if relation == usize::from(schema.temporal_relation) {
                return Err(error_at(
                    edge,
                    "temporal edges only exist between keyframes".into(),
                ));
            }
            if source == target && source.is_some() {
                return Err(error_at(edge, "an edge from a node to itself".into()));
            }
            if let (Some(s), Some(t)) = (source, target) {
                graph.add_symmetric_relation(s, t, RelationSet::single(relation as u8));
            }
        }
        if graph.relations.is_empty() {
            dropped_keyframes.push(frame);
        } else {
            keyframes.push(graph);
        }
    }
    Ok(ParsedGraphml {
        keyframes,
        dropped_keyframes,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = r#"<?xml version='1.0' encoding='UTF-8'?>
<GraphML>
  <ReplaceObject>
    <Object id="3" obj="null"/>
    <Object id="4" obj="Cucumber"/>
    <Object id="13" obj="Hand"/>
  </ReplaceObject>
 <KeyFrame ID="368">
  <Node pos_X="0.4" pos_Y="-0.3" pos_Z="1.0" type="Unknown" id="3"/>
  <Node pos_X="-0.35" pos_Y="-0.27" pos_Z="0.81" type="Unknown" id="4"/>
  <Node pos_X="-0.2" pos_Y="0.13" pos_Z="0.65" type="Unknown" id="13"/>
  <Edge target="4" relation="NoConnection" source="3"/>
  <Edge target="13" relation="Touching" source="4"/>
 </KeyFrame>
 <KeyFrame ID="400">
  <Node pos_X="0.4" pos_Y="-0.3" pos_Z="1.0" type="Unknown" id="3"/>
  <Node pos_X="-0.35" pos_Y="-0.27" pos_Z="0.81" type="Unknown" id="4"/>
  <Edge target="4" relation="Touching" source="3"/>
 </KeyFrame>
</GraphML>"#;

    fn parse(text: &str) -> Result<ParsedGraphml> {
        let schema = Schema::maniac().expect("schema");
        parse_graphml(Path::new("demo/GraphML.xml"), text, &schema, "Demo_01")
    }

    #[test]
    fn drops_null_segments_and_keyframes_left_without_edges() {
        let parsed = parse(SAMPLE).expect("parse");
        assert_eq!(parsed.dropped_keyframes, vec![400]);
        assert_eq!(parsed.keyframes.len(), 1);
        let g = &parsed.keyframes[0];
        assert_eq!(g.frames, vec![368]);
        assert_eq!(
            g.objects
                .iter()
                .map(|o| o.instance.as_str())
                .collect::<Vec<_>>(),
            ["4", "13"]
        );
        assert_eq!(g.objects[1].class, 12);
        assert_eq!(g.objects[0].position, Some([-0.35, -0.27, 0.81]));
        // one listed pair -> two directed edges
        assert_eq!(g.relations.len(), 2);
        assert!(
            g.relations
                .iter()
                .all(|r| r.types == RelationSet::single(2))
        );
        assert!(parsed.warnings.is_empty());
    }

    #[test]
    fn a_segment_listed_twice_takes_the_later_class_and_warns() {
        let text = SAMPLE.replace(
            "<Object id=\"13\" obj=\"Hand\"/>",
            "<Object id=\"13\" obj=\"Hand\"/><Object id=\"13\" obj=\"Arm\"/>",
        );
        let parsed = parse(&text).expect("parse");
        assert_eq!(parsed.keyframes[0].objects[1].class, 1);
        assert_eq!(parsed.warnings.len(), 1);
        assert!(
            parsed.warnings[0].contains("\"13\""),
            "{:?}",
            parsed.warnings
        );
    }

    #[test]
    fn errors_name_the_file_line_and_element() {
        let bad = SAMPLE.replace("obj=\"Hand\"", "obj=\"Spaceship\"");
        let text = parse(&bad).expect_err("unknown class").to_string();
        assert!(text.starts_with("demo/GraphML.xml:6:"), "{text}");
        assert!(
            text.contains("<Object>") && text.contains("Spaceship"),
            "{text}"
        );

        let bad = SAMPLE.replace("pos_Z=\"0.81\"", "pos_Z=\"nan\"");
        let text = parse(&bad).expect_err("nan").to_string();
        assert!(text.contains("<Node>") && text.contains("pos_Z"), "{text}");

        let bad = SAMPLE.replace("source=\"4\"", "source=\"99\"");
        assert!(
            parse(&bad)
                .expect_err("dangling")
                .to_string()
                .contains("\"99\"")
        );

        let text = parse(&SAMPLE[..300]).expect_err("truncated").to_string();
        assert!(
            text.starts_with("demo/GraphML.xml: malformed XML"),
            "{text}"
        );
    }
}
