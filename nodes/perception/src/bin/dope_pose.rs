//! `dope_pose`: DOPE-contract networks (ONNX through `ort`) on every colour image ->
//! `/object_poses` (poses, boxes, projected cuboids) and `/object_markers` (cuboids).
//! Camera from `/camera/color/camera_info`. With `dope.depth_refinement.enabled` each colour
//! image is paired with its aligned depth by capture stamp and the poses are refined on it.
//! `main` only sets up; `run` loops over typed events. A frame that fails (bad image,
//! network error) is logged and skipped.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Parser;
use manigraph_perception::color_depth::ColorDepth;
use manigraph_perception::dope_estimator::{DopeEstimator, DopeEstimatorConfig, object_markers};
use manigraph_perception::geometry::Intrinsics;
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_perception::sync::SyncConfig;
use manigraph_runtime::registry::{
    CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE, OBJECT_MARKERS, OBJECT_POSES,
};
use manigraph_runtime::{Health, RosNode, RosSettings, Shutdown, StopReason, load_config};
use serde::Deserialize;

#[path = "common/camera_intake.rs"]
mod camera_intake;
use camera_intake::{CameraIntake, CameraStreams};

const NODE_NAME: &str = "dope_pose";

#[derive(Parser)]
#[command(about = "Object poses from DOPE-contract ONNX networks")]
struct Cli {
    /// YAML config (`ros:`, `dope:`, `sync:`, `camera:`).
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    dope: DopeEstimatorConfig,
    /// Pairing of colour and depth by capture stamp (with depth refinement).
    sync: SyncConfig,
    /// Fixed intrinsics; unset: from the camera info topic.
    camera: Option<Intrinsics>,
    /// Run the networks on the newest complete frame only, dropping the frames queued
    /// behind it (default on: a backlog only adds latency once the networks take longer
    /// than a frame interval). Off: every frame, in order, however late.
    latest_frame_only: bool,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            ros: RosSettings::default(),
            dope: DopeEstimatorConfig::default(),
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
    let runtime = OnnxRuntime::load(&runtime_library())?;
    let mut estimator = DopeEstimator::new(config.dope.clone(), &runtime)?;
    for model in &config.dope.models {
        tracing::info!(class = %model.class_name, network = %model.network.display(), "DOPE network loaded");
    }
    let with_depth = config.dope.depth_refinement.enabled;
    // Colour alone, or colour + aligned depth paired by capture stamp.
    let mut intake = CameraIntake::new(with_depth, config.sync, config.camera);
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let poses_out = node.publisher(OBJECT_POSES)?;
    let markers_out = node.publisher(OBJECT_MARKERS)?;
    let images_in = node.subscription(COLOR_IMAGE)?;
    let depth_in = if with_depth {
        Some(node.subscription(DEPTH_IMAGE)?)
    } else {
        None
    };
    let camera_in = node.subscription(CAMERA_INFO)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());
    // Network runs and frames, for the mean number of networks a frame ran (`schedule`).
    let (mut network_runs, mut frames_run) = (0u64, 0u64);
    let networks_per_frame = |runs: u64, frames: u64| {
        if frames > 0 {
            tracing::info!(
                "networks per frame: {:.2} of {}",
                runs as f64 / frames as f64,
                config.dope.models.len()
            );
        }
    };

    let stop = smol::block_on(async {
        let mut depth_stream = depth_in.as_ref().map(|d| Box::pin(d.async_stream()));
        let mut streams = CameraStreams {
            colors: pin!(images_in.async_stream()),
            depths: depth_stream.as_mut().map(|s| s.as_mut()),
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
                let image = &pair.color;
                let Some(intrinsics) = intake.intrinsics() else {
                    continue;
                };
                if pair.depth_unreadable {
                    tracing::warn!("depth image is not 16UC1 of the stated size: poses unrefined");
                }
                let depth_view = pair.depth();
                let result = estimator.process_with_depth(image, &intrinsics, depth_view.as_ref());
                network_runs += estimator.networks_run() as u64;
                frames_run += 1;
                match result {
                    Ok(poses) => {
                        let markers = object_markers(&poses);
                        match poses_out.async_publish(poses).await {
                            Ok(()) => health.published += 1,
                            Err(e) => {
                                health.errors += 1;
                                tracing::warn!("publishing object poses failed: {e:?}");
                            }
                        }
                        let _ = markers_out.async_publish(markers).await;
                    }
                    Err(e) => {
                        health.errors += 1;
                        tracing::error!(
                            "frame at {}.{:09}: {e}",
                            image.header.stamp.sec,
                            image.header.stamp.nanosec
                        );
                    }
                }
                health.record_latency(taken.received.elapsed());
            }
            health.dropped = intake.dropped();
            if health.maybe_log() {
                networks_per_frame(network_runs, frames_run);
            }
            if taken.closed {
                return StopReason::InputsClosed;
            }
        }
    });
    networks_per_frame(network_runs, frames_run);
    health.finish();
    Ok(stop)
}
