//! `hand_box`: hand keypoints from an OpenPose-contract network or the MediaPipe palm +
//! landmark networks (ONNX through `ort`) on each colour image, paired with its aligned
//! depth by capture stamp -> box around the keypoints -> mean valid depth -> 3D position ->
//! `/hand_detection`. `main` only sets up; `run` loops over typed events.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Parser;
use manigraph_perception::color_depth::ColorDepth;
use manigraph_perception::geometry::Intrinsics;
use manigraph_perception::hand_backends::{
    HandBackend, HandBackendConfig, HandBoxConfig, hand_detection,
};
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_perception::sync::SyncConfig;
use manigraph_runtime::registry::{CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE, HAND_DETECTION};
use manigraph_runtime::{Health, RosNode, RosSettings, Shutdown, StopReason, load_config};
use serde::Deserialize;

#[path = "common/camera_intake.rs"]
mod camera_intake;
use camera_intake::{CameraIntake, CameraStreams};

const NODE_NAME: &str = "hand_box";

#[derive(Parser)]
#[command(about = "Hand box and 3D position from hand keypoint networks and depth")]
struct Cli {
    /// YAML config (`ros:`, `hand:`, `box:`, `sync:`, `camera:`).
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Debug, Deserialize)]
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
    /// Run the network on the newest complete frame only, dropping the frames queued behind
    /// it (default on, as `dope_pose`: once the network falls behind the camera, working
    /// through the backlog only delays every hand detection and the pairing waits for it).
    /// Off: every frame, in order, however late.
    latest_frame_only: bool,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            ros: RosSettings::default(),
            hand: None,
            hand_box: HandBoxConfig::default(),
            sync: SyncConfig::default(),
            camera: None,
            latest_frame_only: true,
        }
    }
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
    let mut intake = CameraIntake::new(true, config.sync, config.camera);
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let hands_out = node.publisher(HAND_DETECTION)?;
    let color_in = node.subscription(COLOR_IMAGE)?;
    let depth_in = node.subscription(DEPTH_IMAGE)?;
    let camera_in = node.subscription(CAMERA_INFO)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());

    let stop = smol::block_on(async {
        let mut streams = CameraStreams {
            colors: pin!(color_in.async_stream()),
            depths: Some(pin!(depth_in.async_stream())),
            cameras: pin!(camera_in.async_stream()),
        };
        loop {
            let next = intake.next(
                &mut streams,
                &shutdown,
                &mut health,
                config.latest_frame_only,
            );
            let taken = match next.await {
                Ok(taken) => taken,
                Err(reason) => return reason,
            };
            for set in taken.sets {
                let Some(pair) = ColorDepth::from_set(set) else {
                    continue;
                };
                let color = &pair.color;
                // Without intrinsics there is no 3D position, and a detection without one
                // would read downstream as "no hand": the frame is skipped.
                let Some(intrinsics) = intake.intrinsics() else {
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
                            Some(&intrinsics),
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
                health.record_latency(taken.received.elapsed());
            }
            health.dropped = intake.dropped();
            health.maybe_log();
            if taken.closed {
                return StopReason::InputsClosed;
            }
        }
    });
    health.finish();
    Ok(stop)
}
