//! `dope_pose`: DOPE-contract networks (ONNX through `ort`) on every colour image ->
//! `/object_poses` (poses, boxes, projected cuboids) and `/object_markers` (cuboids).
//! Camera from `/camera/color/camera_info`. `main` only sets up; `run` loops over typed
//! events. A frame that fails (bad image, network error) is logged and skipped.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use manigraph_msgs::{CameraInfo, Image};
use manigraph_perception::dope_estimator::{
    DopeEstimator, DopeEstimatorConfig, intrinsics_of, object_markers,
};
use manigraph_perception::geometry::Intrinsics;
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_runtime::registry::{CAMERA_INFO, COLOR_IMAGE, OBJECT_MARKERS, OBJECT_POSES};
use manigraph_runtime::{
    Health, Input, RosNode, RosSettings, Shutdown, StopReason, load_config, next_input,
};
use serde::Deserialize;

const NODE_NAME: &str = "dope_pose";

#[derive(Parser)]
#[command(about = "Object poses from DOPE-contract ONNX networks")]
struct Cli {
    /// YAML config (`ros:`, `dope:`, `camera:`).
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    dope: DopeEstimatorConfig,
    /// Fixed intrinsics; unset: from the camera info topic.
    camera: Option<Intrinsics>,
}

enum Incoming {
    Image(Box<Image>),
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
    let runtime = OnnxRuntime::load(&runtime_library())?;
    let mut estimator = DopeEstimator::new(config.dope.clone(), &runtime)?;
    for model in &config.dope.models {
        tracing::info!(class = %model.class_name, network = %model.network.display(), "DOPE network loaded");
    }
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let poses_out = node.publisher(OBJECT_POSES)?;
    let markers_out = node.publisher(OBJECT_MARKERS)?;
    let images_in = node.subscription(COLOR_IMAGE)?;
    let camera_in = node.subscription(CAMERA_INFO)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());
    let mut camera = config.camera;
    let mut warned_no_camera = false;

    let stop = smol::block_on(async {
        let mut images = pin!(images_in.async_stream());
        let mut cameras = pin!(camera_in.async_stream());
        loop {
            let inputs = smol::future::or(
                next_input(&mut images, COLOR_IMAGE.name, |m| {
                    Incoming::Image(Box::new(m))
                }),
                next_input(&mut cameras, CAMERA_INFO.name, |m| {
                    Incoming::Camera(Box::new(m))
                }),
            );
            let step = smol::future::or(async { Step::Stop(shutdown.wait().await) }, async {
                Step::Input(inputs.await)
            })
            .await;
            let received = Instant::now();
            let image = match step {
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
                Step::Input(Input::Message(Incoming::Image(image))) => image,
            };
            health.received += 1;
            let Some(intrinsics) = camera else {
                if !warned_no_camera {
                    tracing::warn!("no {} yet: images skipped", CAMERA_INFO.name);
                    warned_no_camera = true;
                }
                health.dropped += 1;
                continue;
            };
            match estimator.process(&image, &intrinsics) {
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
            health.record_latency(received.elapsed());
            health.maybe_log();
        }
    });
    health.finish();
    Ok(stop)
}
