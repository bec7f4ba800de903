//! `hand_box`: hand keypoints from an OpenPose-contract network or the MediaPipe palm +
//! landmark networks (ONNX through `ort`) on each colour image, paired with its aligned
//! depth by capture stamp -> box around the keypoints -> mean valid depth -> 3D position ->
//! `/hand_detection`. `main` only sets up; `run` loops over typed events.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use manigraph_msgs::{CameraInfo, Image};
use manigraph_perception::color_depth::{ColorDepth, ColorDepthPart};
use manigraph_perception::dope_estimator::intrinsics_of;
use manigraph_perception::geometry::Intrinsics;
use manigraph_perception::hand_backends::{
    HandBackend, HandBackendConfig, HandBoxConfig, hand_detection,
};
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_perception::sync::{ApproximateSync, SyncConfig};
use manigraph_runtime::registry::{CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE, HAND_DETECTION};
use manigraph_runtime::{
    Health, Input, RosNode, RosSettings, Shutdown, StopReason, load_config, next_input,
};
use serde::Deserialize;

const NODE_NAME: &str = "hand_box";

#[derive(Parser)]
#[command(about = "Hand box and 3D position from hand keypoint networks and depth")]
struct Cli {
    /// YAML config (`ros:`, `hand:`, `box:`, `sync:`, `camera:`).
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    /// The back-end (`backend: openpose | mediapipe` and its networks).
    hand: Option<HandBackendConfig>,
    #[serde(rename = "box")]
    hand_box: HandBoxConfig,
    /// Pairing of colour and depth by capture stamp.
    sync: SyncConfig,
    /// Fixed intrinsics; unset: from the camera info topic.
    camera: Option<Intrinsics>,
}

enum Incoming {
    Part(usize, i64, ColorDepthPart),
    Camera(Box<CameraInfo>),
}

enum Step {
    Input(Input<Incoming>),
    Stop(StopReason),
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let config: NodeConfig = load_config(cli.config.as_deref())?;
    let backend_config = config
        .hand
        .clone()
        .context("no hand back-end configured (hand: {backend: openpose | mediapipe, ...})")?;
    let runtime = OnnxRuntime::load(&runtime_library())?;
    let mut backend = HandBackend::new(&backend_config, &runtime)?;
    tracing::info!(backend = ?backend_config, "hand back-end loaded");
    let mut sync: ApproximateSync<ColorDepthPart> = ApproximateSync::new(2, config.sync);
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let hands_out = node.publisher(HAND_DETECTION)?;
    let color_in = node.subscription(COLOR_IMAGE)?;
    let depth_in = node.subscription(DEPTH_IMAGE)?;
    let camera_in = node.subscription(CAMERA_INFO)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());
    let mut camera = config.camera;
    // Frames seen before any camera info: without intrinsics there is no 3D position, and
    // a detection without one would read downstream as "no hand".
    let mut frames_without_camera = 0u64;

    let stop = smol::block_on(async {
        let mut colors = pin!(color_in.async_stream());
        let mut depths = pin!(depth_in.async_stream());
        let mut cameras = pin!(camera_in.async_stream());
        loop {
            let inputs = smol::future::or(
                next_input(&mut colors, COLOR_IMAGE.name, |m: Image| {
                    Incoming::Part(0, m.header.stamp.to_nanos(), ColorDepthPart::Color(m))
                }),
                smol::future::or(
                    next_input(&mut depths, DEPTH_IMAGE.name, |m: Image| {
                        Incoming::Part(1, m.header.stamp.to_nanos(), ColorDepthPart::Depth(m))
                    }),
                    next_input(&mut cameras, CAMERA_INFO.name, |m| {
                        Incoming::Camera(Box::new(m))
                    }),
                ),
            );
            let step = smol::future::or(async { Step::Stop(shutdown.wait().await) }, async {
                Step::Input(inputs.await)
            })
            .await;
            let received = Instant::now();
            let sets = match step {
                Step::Stop(reason) => return reason,
                Step::Input(Input::Closed) => return StopReason::InputsClosed,
                Step::Input(Input::Undecodable { topic, reason }) => {
                    health.errors += 1;
                    tracing::error!("undecodable message on {topic}: {reason}");
                    continue;
                }
                Step::Input(Input::Message(Incoming::Camera(info))) => {
                    if config.camera.is_none() {
                        camera = intrinsics_of(&info).or(camera);
                    }
                    continue;
                }
                Step::Input(Input::Message(Incoming::Part(stream, stamp, part))) => {
                    health.received += 1;
                    sync.push(stream, stamp, part)
                }
            };
            for set in sets {
                let Some(pair) = ColorDepth::from_set(set) else {
                    continue;
                };
                let color = &pair.color;
                let Some(intrinsics) = camera.as_ref() else {
                    if frames_without_camera == 0 {
                        tracing::warn!("no {} yet: images skipped", CAMERA_INFO.name);
                    }
                    frames_without_camera += 1;
                    continue;
                };
                if pair.depth_unreadable {
                    tracing::warn!(
                        "depth image is not 16UC1 of the stated size: position left out"
                    );
                }
                let depth_view = pair.depth();
                match backend.keypoints(color) {
                    Ok(keypoints) => {
                        let detection = hand_detection(
                            color,
                            &keypoints,
                            depth_view.as_ref(),
                            Some(intrinsics),
                            &config.hand_box,
                        );
                        match hands_out.async_publish(detection).await {
                            Ok(()) => health.published += 1,
                            Err(e) => {
                                health.errors += 1;
                                tracing::warn!("publishing a hand detection failed: {e:?}");
                            }
                        }
                    }
                    Err(e) => {
                        health.errors += 1;
                        tracing::error!(
                            "frame at {}.{:09}: {e}",
                            color.header.stamp.sec,
                            color.header.stamp.nanosec
                        );
                    }
                }
                health.record_latency(received.elapsed());
            }
            health.dropped = sync.dropped.iter().sum::<u64>() + frames_without_camera;
            health.maybe_log();
        }
    });
    health.finish();
    Ok(stop)
}
