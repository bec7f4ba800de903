//! Perception logic without DDS (plain structs, unit-tested): box geometry and projection,
//! spatial relations (3D SAT for object pairs, 2D SAT + depth for the hand), keyframe
//! detection and the scene-graph builder.

pub mod builder;
pub mod color_depth;
pub mod depth_refine;
pub mod dope;
pub mod dope_estimator;
pub mod geometry;
pub mod hand;
pub mod hand_backends;
pub mod keyframes;
pub mod markers;
pub mod onnx;
pub mod relations;
pub mod sync;
pub mod tracks;
