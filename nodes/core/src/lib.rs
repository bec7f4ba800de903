//! manigraph core: scene graphs and everything about them that needs neither DDS nor ML.
//!
//! - [`vocab`]: vocabularies as data with a tolerant name lookup;
//! - [`schema`]: the MANIAC and Bimacs schemas;
//! - [`graph`]: scene-graph types (objects, multi-relational directed edges);
//! - [`nodelink`]: NetworkX node-link JSON, both ways;
//! - [`window`]: windows of consecutive graphs joined by temporal edges;
//! - [`features`]: dense arrays (`x`, `edge_index`, `edge_attr`, `batch`, `y`);
//! - [`augment`]: detection noise for training windows;
//! - [`random`]: the project's one deterministic generator (SplitMix64).

pub mod augment;
pub mod class_swap;
pub mod features;
pub mod graph;
pub mod nodelink;
pub mod random;
pub mod schema;
pub mod settings;
#[cfg(test)]
mod test_support;
pub mod vocab;
pub mod window;

pub use graph::{OrientedBox, Relation, RelationSet, SceneGraph, SceneObject};
pub use schema::{ActionId, ClassId, RelationId, Schema};
