//! Scene graphs as NetworkX node-link JSON (`networkx.node_link_graph` reads it unchanged).
//!
//! The graph is directed and not a multigraph: one edge per ordered pair whose `relations`
//! attribute lists every relation type of that pair. Edges are written under the key
//! `edges` (NetworkX >= 3.4 default); `links` (older NetworkX) is accepted when reading.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::graph::{OrientedBox, RelationSet, SceneGraph, SceneObject};
use crate::schema::{ActionId, ClassId, RelationId, Schema};

/// Format tag written into the graph attributes; bump when the layout changes.
pub const NODE_LINK_FORMAT: &str = "manigraph-scene-graph/1";

/// A node-link document that could not be turned into a scene graph.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("at JSON path {path}: {message}")]
pub struct NodeLinkError {
    /// Where in the document, e.g. `nodes[3].class` (`.` for the whole document).
    pub path: String,
    pub message: String,
}

impl NodeLinkError {
    fn at(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// A scene graph with the action label it carries, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledGraph {
    pub graph: SceneGraph,
    pub label: Option<ActionId>,
}

#[derive(Serialize, Deserialize)]
struct Document {
    directed: bool,
    multigraph: bool,
    graph: GraphAttributes,
    nodes: Vec<Node>,
    #[serde(alias = "links")]
    edges: Vec<Edge>,
}

#[derive(Serialize, Deserialize)]
struct GraphAttributes {
    #[serde(default)]
    format: Option<String>,
    schema: String,
    sequence: String,
    frames: Vec<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    label: Option<String>,
}

#[derive(Serialize, Deserialize)]
struct Node {
    id: Value,
    instance: String,
    class: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    class_id: Option<ClassId>,
    #[serde(default)]
    step: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    position: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bbox: Option<OrientedBox>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    past_bbox: Option<OrientedBox>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    confidence: Option<f64>,
    /// `SceneObject::seen_for` of a window cut from a sequence (4294967295: since its start).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    seen_for: Option<u32>,
}

#[derive(Serialize, Deserialize)]
struct Edge {
    source: Value,
    target: Value,
    relations: Vec<String>,
}

fn node_id(graph: &SceneGraph, object: &SceneObject) -> String {
    if graph.frames.len() > 1 {
        format!("{}@{}", object.instance, object.step)
    } else {
        object.instance.clone()
    }
}

/// Names of ids that are in range; ids out of range are reported by `validate` first.
fn name_or_id(v: &crate::vocab::Vocabulary, id: usize) -> String {
    v.name(id).map_or_else(|_| id.to_string(), str::to_owned)
}

/// Writes a graph (and optional label) as a node-link JSON value.
pub fn to_node_link(
    graph: &SceneGraph,
    label: Option<ActionId>,
    schema: &Schema,
) -> Result<Value, NodeLinkError> {
    graph
        .validate(Some(schema))
        .map_err(|e| NodeLinkError::at(".", e.to_string()))?;
    let ids: Vec<String> = graph.objects.iter().map(|o| node_id(graph, o)).collect();
    let doc = Document {
        directed: true,
        multigraph: false,
        graph: GraphAttributes {
            format: Some(NODE_LINK_FORMAT.into()),
            schema: schema.name.clone(),
            sequence: graph.sequence.clone(),
            frames: graph.frames.clone(),
            label: label.map(|l| name_or_id(&schema.actions, l.into())),
        },
        nodes: graph
            .objects
            .iter()
            .zip(&ids)
            .map(|(o, id)| Node {
                id: Value::String(id.clone()),
                instance: o.instance.clone(),
                class: name_or_id(&schema.objects, o.class.into()),
                class_id: Some(o.class),
                step: o.step,
                position: o.position,
                bbox: o.bbox,
                past_bbox: o.past_bbox,
                confidence: o.confidence,
                seen_for: o.seen_for,
            })
            .collect(),
        edges: graph
            .relations
            .iter()
            .map(|r| Edge {
                source: Value::String(ids[r.source].clone()),
                target: Value::String(ids[r.target].clone()),
                relations: r
                    .types
                    .iter()
                    .map(|t| name_or_id(&schema.relations, t.into()))
                    .collect(),
            })
            .collect(),
    };
    serde_json::to_value(doc).map_err(|e| NodeLinkError::at(".", e.to_string()))
}

/// Writes a graph as pretty node-link JSON text.
pub fn to_node_link_string(
    graph: &SceneGraph,
    label: Option<ActionId>,
    schema: &Schema,
) -> Result<String, NodeLinkError> {
    let value = to_node_link(graph, label, schema)?;
    serde_json::to_string_pretty(&value).map_err(|e| NodeLinkError::at(".", e.to_string()))
}

/// Parses node-link JSON text; errors name the JSON path of the offending element.
pub fn from_node_link_str(text: &str, schema: &Schema) -> Result<LabelledGraph, NodeLinkError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let doc: Document = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        NodeLinkError::at(path, e.into_inner().to_string())
    })?;
    from_document(doc, schema)
}

/// Parses a node-link JSON value.
pub fn from_node_link(value: Value, schema: &Schema) -> Result<LabelledGraph, NodeLinkError> {
    let doc: Document = serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        NodeLinkError::at(path, e.into_inner().to_string())
    })?;
    from_document(doc, schema)
}

fn from_document(doc: Document, schema: &Schema) -> Result<LabelledGraph, NodeLinkError> {
    if !doc.directed {
        return Err(NodeLinkError::at("directed", "scene graphs are directed"));
    }
    if doc.multigraph {
        return Err(NodeLinkError::at(
            "multigraph",
            "expected one edge per ordered pair carrying a list of relations",
        ));
    }
    if crate::vocab::normalise_name(&doc.graph.schema) != crate::vocab::normalise_name(&schema.name)
    {
        return Err(NodeLinkError::at(
            "graph.schema",
            format!(
                "graph uses schema {:?}, expected {:?}",
                doc.graph.schema, schema.name
            ),
        ));
    }
    if let Some(format) = &doc.graph.format
        && format != NODE_LINK_FORMAT
    {
        return Err(NodeLinkError::at(
            "graph.format",
            format!("unsupported format {format:?} (expected {NODE_LINK_FORMAT:?})"),
        ));
    }
    let label = match &doc.graph.label {
        Some(name) => Some(
            schema
                .actions
                .resolve(name)
                .map_err(|e| NodeLinkError::at("graph.label", e.to_string()))?
                as ActionId,
        ),
        None => None,
    };
    let mut graph = SceneGraph {
        sequence: doc.graph.sequence,
        frames: doc.graph.frames,
        objects: Vec::with_capacity(doc.nodes.len()),
        relations: Vec::new(),
    };
    let mut index_of: HashMap<String, usize> = HashMap::new();
    for (i, node) in doc.nodes.into_iter().enumerate() {
        let path = format!("nodes[{i}]");
        let class = schema
            .objects
            .resolve(&node.class)
            .map_err(|e| NodeLinkError::at(format!("{path}.class"), e.to_string()))?
            as ClassId;
        if let Some(id) = node.class_id
            && id != class
        {
            return Err(NodeLinkError::at(
                format!("{path}.class_id"),
                format!(
                    "class_id {id} disagrees with class {:?} (id {class})",
                    node.class
                ),
            ));
        }
        if index_of.insert(node.id.to_string(), i).is_some() {
            return Err(NodeLinkError::at(
                format!("{path}.id"),
                format!("duplicate node id {}", node.id),
            ));
        }
        graph.objects.push(SceneObject {
            instance: node.instance,
            class,
            step: node.step,
            position: node.position,
            bbox: node.bbox,
            past_bbox: node.past_bbox,
            confidence: node.confidence,
            seen_for: node.seen_for,
        });
    }
    for (i, edge) in doc.edges.into_iter().enumerate() {
        let path = format!("edges[{i}]");
        let endpoint = |v: &Value, field: &str| {
            index_of.get(&v.to_string()).copied().ok_or_else(|| {
                NodeLinkError::at(format!("{path}.{field}"), format!("no node with id {v}"))
            })
        };
        let (source, target) = (
            endpoint(&edge.source, "source")?,
            endpoint(&edge.target, "target")?,
        );
        let mut types = RelationSet::EMPTY;
        for (k, name) in edge.relations.iter().enumerate() {
            let id = schema
                .relations
                .resolve(name)
                .map_err(|e| NodeLinkError::at(format!("{path}.relations[{k}]"), e.to_string()))?;
            types.insert(id as RelationId);
        }
        if types.is_empty() {
            return Err(NodeLinkError::at(
                format!("{path}.relations"),
                "an edge needs at least one relation",
            ));
        }
        if graph
            .relations
            .iter()
            .any(|r| r.source == source && r.target == target)
        {
            return Err(NodeLinkError::at(path, "ordered pair listed twice"));
        }
        graph.add_relation(source, target, types);
    }
    graph
        .validate(Some(schema))
        .map_err(|e| NodeLinkError::at(".", e.to_string()))?;
    Ok(LabelledGraph { graph, label })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (Schema, SceneGraph) {
        let schema = Schema::maniac().expect("schema");
        let mut g = SceneGraph::new("Chopping_01", 368);
        let mut hand = SceneObject::new("13", 12);
        hand.position = Some([-0.204701, 0.135495, 0.650636]);
        g.objects.push(hand);
        g.objects.push(SceneObject::new("4", 10));
        g.add_symmetric_relation(0, 1, RelationSet::single(2));
        (schema, g)
    }

    #[test]
    fn round_trip_is_identical() {
        let (schema, g) = sample();
        let text = to_node_link_string(&g, Some(0), &schema).expect("write");
        let back = from_node_link_str(&text, &schema).expect("read");
        assert_eq!(back.graph, g);
        assert_eq!(back.label, Some(0));
    }

    #[test]
    fn uses_networkx_keys() {
        let (schema, g) = sample();
        let v = to_node_link(&g, None, &schema).expect("write");
        assert_eq!(v["directed"], true);
        assert_eq!(v["multigraph"], false);
        assert_eq!(v["nodes"][0]["id"], "13");
        assert_eq!(v["edges"][0]["relations"][0], "touching");
        assert!(v["graph"].get("label").is_none());
    }

    #[test]
    fn accepts_the_older_links_key() {
        let (schema, g) = sample();
        let text = to_node_link_string(&g, None, &schema)
            .expect("write")
            .replace("\"edges\"", "\"links\"");
        assert_eq!(from_node_link_str(&text, &schema).expect("read").graph, g);
    }

    #[test]
    fn errors_name_the_json_path() {
        let (schema, g) = sample();
        let text = to_node_link_string(&g, None, &schema).expect("write");
        let bad_class = text.replace("\"Cucumber\"", "\"Spaceship\"");
        let e = from_node_link_str(&bad_class, &schema).expect_err("unknown class");
        assert_eq!(e.path, "nodes[1].class");
        assert!(e.message.contains("Spaceship"));

        let bad_type = text.replace("\"step\": 0", "\"step\": \"zero\"");
        let e = from_node_link_str(&bad_type, &schema).expect_err("wrong type");
        assert!(e.path.starts_with("nodes[0].step"), "{e}");

        let bad_edge = text.replace("\"target\": \"4\"", "\"target\": \"99\"");
        let e = from_node_link_str(&bad_edge, &schema).expect_err("dangling edge");
        assert_eq!(e.path, "edges[0].target");

        let e = from_node_link_str(&text[..text.len() / 2], &schema).expect_err("truncated");
        assert!(e.message.contains("EOF"), "{e}");
    }
}
