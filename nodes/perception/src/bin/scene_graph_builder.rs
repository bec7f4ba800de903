//! `scene_graph_builder`: synchronised frames from `sync_listener` (`input:
//! synchronized_frame`), or object poses + hand detections paired here by capture stamp
//! (`input: detections`) -> `/scene_graph` and `/scene_graph_markers`. `main` only sets up; `run` loops over typed
//! events. Bad detections are left out of the graph with a logged reason.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use manigraph_msgs::{CameraInfo, HandDetection, ObjectPoseArray, SynchronizedFrame};
use manigraph_perception::builder::{BuilderConfig, SceneGraphBuilder};
use manigraph_perception::markers::scene_graph_markers;
use manigraph_perception::sync::{ApproximateSync, SyncConfig};
use manigraph_runtime::registry::{
    CAMERA_INFO, HAND_DETECTION, OBJECT_POSES, SCENE_GRAPH, SCENE_GRAPH_MARKERS, SYNCHRONIZED_FRAME,
};
use manigraph_runtime::{
    Health, Input, RosNode, RosSettings, Shutdown, StopReason, load_config, next_input,
};
use serde::Deserialize;

const NODE_NAME: &str = "scene_graph_builder";

#[derive(Parser)]
#[command(about = "Build scene graphs from object poses and hand detections")]
struct Cli {
    /// YAML config (`ros:`, `input:`, `builder:`, `sync:`, `use_hand:`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Recording id copied into every graph (overrides `builder.recording_id`).
    #[arg(long)]
    recording_id: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    input: BuilderInput,
    builder: BuilderConfig,
    /// Pairing of object poses with hand detections by capture stamp.
    sync: SyncConfig,
    /// Wait for a hand detection for every pose frame (false: graphs of objects only).
    use_hand: bool,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            ros: RosSettings::default(),
            input: BuilderInput::Detections,
            builder: BuilderConfig::default(),
            sync: SyncConfig::default(),
            use_hand: true,
        }
    }
}

/// Where the builder's frames come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum BuilderInput {
    /// `/object_poses` + `/hand_detection` (+ camera info), paired here.
    Detections,
    /// `/synchronized_frame` from `sync_listener` (it carries all of them).
    SynchronizedFrame,
}

/// What the loop reacts to.
enum Incoming {
    Frame(Box<SynchronizedFrame>),
    Poses(ObjectPoseArray),
    Hand(HandDetection),
    Camera(Box<CameraInfo>),
}

enum Step {
    Input(Input<Incoming>),
    Stop(StopReason),
}

/// A frame waiting for its partner in the synchroniser.
enum Part {
    Poses(ObjectPoseArray),
    Hand(HandDetection),
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let mut config: NodeConfig = load_config(cli.config.as_deref())?;
    if let Some(id) = cli.recording_id {
        config.builder.recording_id = id;
    }
    let schema = manigraph_core::Schema::maniac().context("the MANIAC vocabulary")?;
    let mut builder = SceneGraphBuilder::new(config.builder.clone(), schema)?;
    let mut sync: ApproximateSync<Part> = ApproximateSync::new(2, config.sync);
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let graphs = node.publisher(SCENE_GRAPH)?;
    let markers = node.publisher(SCENE_GRAPH_MARKERS)?;
    let poses_in = node.subscription(OBJECT_POSES)?;
    let hands_in = node.subscription(HAND_DETECTION)?;
    let camera_in = node.subscription(CAMERA_INFO)?;
    let frames_in = node.subscription(SYNCHRONIZED_FRAME)?;
    let from_frames = config.input == BuilderInput::SynchronizedFrame;
    tracing::info!(input = ?config.input, "building scene graphs");
    let mut health = Health::new(NODE_NAME, config.ros.health_period());

    let stop = smol::block_on(async {
        let mut poses = pin!(poses_in.async_stream());
        let mut hands = pin!(hands_in.async_stream());
        let mut cameras = pin!(camera_in.async_stream());
        let mut synchronized = pin!(frames_in.async_stream());
        loop {
            let inputs = smol::future::or(
                smol::future::or(
                    next_input(&mut synchronized, SYNCHRONIZED_FRAME.name, |m| {
                        Incoming::Frame(Box::new(m))
                    }),
                    next_input(&mut poses, OBJECT_POSES.name, Incoming::Poses),
                ),
                smol::future::or(
                    next_input(&mut hands, HAND_DETECTION.name, Incoming::Hand),
                    next_input(&mut cameras, CAMERA_INFO.name, |m| {
                        Incoming::Camera(Box::new(m))
                    }),
                ),
            );
            let step = smol::future::or(async { Step::Stop(shutdown.wait().await) }, async {
                Step::Input(inputs.await)
            });
            // Latency counts from the arrival of the input, not from the start of the wait.
            let step = step.await;
            let received = Instant::now();
            let frames: Vec<(ObjectPoseArray, Option<HandDetection>)> = match step {
                Step::Stop(reason) => return reason,
                Step::Input(Input::Closed) => return StopReason::InputsClosed,
                Step::Input(Input::Undecodable { topic, reason }) => {
                    health.dropped += 1;
                    tracing::error!("undecodable message on {topic}: {reason}");
                    Vec::new()
                }
                Step::Input(Input::Message(Incoming::Frame(frame))) if from_frames => {
                    health.received += 1;
                    let frame = *frame;
                    builder.set_camera_info(&frame.camera_info);
                    vec![(frame.object_poses, config.use_hand.then_some(frame.hand))]
                }
                Step::Input(Input::Message(Incoming::Frame(_))) => Vec::new(),
                Step::Input(Input::Message(_)) if from_frames => Vec::new(),
                Step::Input(Input::Message(Incoming::Camera(info))) => {
                    builder.set_camera_info(&info);
                    Vec::new()
                }
                Step::Input(Input::Message(Incoming::Poses(p))) if !config.use_hand => {
                    health.received += 1;
                    vec![(p, None)]
                }
                Step::Input(Input::Message(Incoming::Poses(p))) => {
                    health.received += 1;
                    let stamp = p.header.stamp.to_nanos();
                    pair(sync.push(0, stamp, Part::Poses(p)))
                }
                Step::Input(Input::Message(Incoming::Hand(h))) if config.use_hand => {
                    health.received += 1;
                    let stamp = h.header.stamp.to_nanos();
                    pair(sync.push(1, stamp, Part::Hand(h)))
                }
                Step::Input(Input::Message(Incoming::Hand(_))) => Vec::new(),
            };
            for (poses, hand) in frames {
                let built = builder.process(&poses, hand.as_ref());
                for warning in &built.warnings {
                    tracing::warn!("{warning}");
                }
                let marker_array = scene_graph_markers(&built.graph);
                match graphs.async_publish(built.graph).await {
                    Ok(()) => health.published += 1,
                    Err(e) => {
                        health.errors += 1;
                        tracing::warn!("publishing a scene graph failed: {e:?}");
                    }
                }
                let _ = markers.async_publish(marker_array).await;
                health.record_latency(received.elapsed());
            }
            health.dropped = health.dropped.max(sync.dropped.iter().sum());
            health.maybe_log();
        }
    });
    health.finish();
    Ok(stop)
}

/// The (poses, hand) frames of the synchroniser's complete sets.
fn pair(sets: Vec<Vec<(i64, Part)>>) -> Vec<(ObjectPoseArray, Option<HandDetection>)> {
    sets.into_iter()
        .filter_map(|set| {
            let mut poses = None;
            let mut hand = None;
            for (_, part) in set {
                match part {
                    Part::Poses(p) => poses = Some(p),
                    Part::Hand(h) => hand = Some(h),
                }
            }
            poses.map(|p| (p, hand))
        })
        .collect()
}
