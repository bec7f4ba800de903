//! Synthetic manipulation demonstrations (no DDS, no camera): a scripted hand proxy performs
//! each MANIAC action with coloured cuboids on a table; every frame is rendered through a
//! pinhole camera (colour and exact depth) and comes with its ground truth (object poses,
//! hand box and position, touching relations from exact 3D geometry, the action label).
//! Deterministic from a seed.

pub mod compare;
pub mod depth_noise;
pub mod detections;
pub mod hand_model;
pub mod probe;
pub mod render;
pub mod scene;
pub mod script;
pub mod training;
pub mod truth;
pub mod writer;

pub use compare::{Agreement, graph_matches, touching_pairs};
pub use depth_noise::DepthNoise;
pub use detections::{DetectionError, Detections, GroundTruthDetector, NoiseConfig};
pub use probe::{PipelineProbe, ProbeReport};
pub use render::{RenderStyle, RenderedFrame, render_frame, render_styled};
pub use scene::{Camera, Entity, OBJECT_MODELS, ObjectModel, SceneState, object_model};
pub use script::{
    ACTIONS, Bystanders, CoverDrop, CoverLift, Demonstration, PUSHED_OBJECTS, PushedObject,
    SIDEWAYS_LIFT, STACKED_PAIRS, SceneChoice, StackedPair, VARIED_BASES, VARIED_MOVED_OBJECTS,
    VARIED_PUSHED_OBJECTS, demonstration, demonstration_among,
};
pub use training::{
    HandSample, SceneOptions, TrainingSample, hand_training_sample, symmetric_equivalents,
    training_sample, training_sample_with,
};
pub use truth::{DemoTruth, FrameTruth, TruthError, frame_truth};
pub use writer::{BagWriterError, write_realsense_bag};
