//! `dope_pose`: DOPE-contract networks (ONNX through `ort`) on every colour image ->
//! `/object_poses` (poses, boxes, projected cuboids) and `/object_markers` (cuboids).
//! Camera from `/camera/color/camera_info`. With `dope.depth_refinement.enabled` each colour
//! image is paired with its aligned depth by capture stamp and the poses are refined on it.
//! `main` only sets up; `run` loops over typed events. A frame that fails (bad image,
//! network error) is logged and skipped.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use manigraph_msgs::{CameraInfo, Image};
use manigraph_perception::color_depth::{ColorDepth, ColorDepthPart};
use manigraph_perception::dope_estimator::{
    DopeEstimator, DopeEstimatorConfig, intrinsics_of, object_markers,
};
use manigraph_perception::geometry::Intrinsics;
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_perception::sync::{ApproximateSync, SyncConfig, keep_newest};
use manigraph_runtime::registry::{
    CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE, OBJECT_MARKERS, OBJECT_POSES,
};
use manigraph_runtime::{
    Health, Input, RosNode, RosSettings, Shutdown, StopReason, load_config, next_input,
};
use serde::Deserialize;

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

enum Incoming {
    Part(usize, i64, ColorDepthPart),
    Camera(Box<CameraInfo>),
}

enum Step {
    Input(Input<Incoming>),
    Stop(StopReason),
}

type FrameSet = Vec<(i64, ColorDepthPart)>;

/// What one input did to the node's state.
enum Absorbed {
    /// Colour (+ depth) sets that became complete (maybe none).
    Sets(Vec<FrameSet>),
    Closed,
}

/// Files one input: camera info updates the intrinsics (unless fixed by the config),
/// image parts go to the pairing; an undecodable message is counted and logged.
fn absorb(
    input: Input<Incoming>,
    sync: &mut ApproximateSync<ColorDepthPart>,
    health: &mut Health,
    camera: &mut Option<Intrinsics>,
    camera_from_topic: bool,
) -> Absorbed {
    match input {
        Input::Closed => Absorbed::Closed,
        Input::Undecodable { topic, reason } => {
            health.errors += 1;
            tracing::error!("undecodable message on {topic}: {reason}");
            Absorbed::Sets(Vec::new())
        }
        Input::Message(Incoming::Camera(info)) => {
            if camera_from_topic {
                *camera = intrinsics_of(&info).or(*camera);
            }
            Absorbed::Sets(Vec::new())
        }
        Input::Message(Incoming::Part(stream, stamp, part)) => {
            if stream == 0 {
                health.received += 1;
            }
            Absorbed::Sets(sync.push(stream, stamp, part))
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
    let mut sync: ApproximateSync<ColorDepthPart> =
        ApproximateSync::new(if with_depth { 2 } else { 1 }, config.sync);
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
    let mut camera = config.camera;
    // Frames seen before any camera info (skipped: no intrinsics, no pose).
    let mut frames_without_camera = 0u64;

    let stop = smol::block_on(async {
        let mut images = pin!(images_in.async_stream());
        let mut depths = depth_in.as_ref().map(|d| Box::pin(d.async_stream()));
        let mut cameras = pin!(camera_in.async_stream());
        let mut stale_frames = 0u64;
        loop {
            // The next input of any stream (a macro: built once to wait, then again to drain).
            macro_rules! next_any {
                () => {{
                    let depth_input = async {
                        match depths.as_mut() {
                            Some(stream) => {
                                next_input(&mut stream.as_mut(), DEPTH_IMAGE.name, |m: Image| {
                                    Incoming::Part(
                                        1,
                                        m.header.stamp.to_nanos(),
                                        ColorDepthPart::Depth(m),
                                    )
                                })
                                .await
                            }
                            None => std::future::pending().await,
                        }
                    };
                    smol::future::or(
                        next_input(&mut images, COLOR_IMAGE.name, |m: Image| {
                            Incoming::Part(0, m.header.stamp.to_nanos(), ColorDepthPart::Color(m))
                        }),
                        smol::future::or(
                            depth_input,
                            next_input(&mut cameras, CAMERA_INFO.name, |m| {
                                Incoming::Camera(Box::new(m))
                            }),
                        ),
                    )
                }};
            }
            let step = smol::future::or(async { Step::Stop(shutdown.wait().await) }, async {
                Step::Input(next_any!().await)
            })
            .await;
            let received = Instant::now();
            let camera_from_topic = config.camera.is_none();
            let mut inputs_closed = false;
            let mut take = |input| {
                absorb(
                    input,
                    &mut sync,
                    &mut health,
                    &mut camera,
                    camera_from_topic,
                )
            };
            let mut sets = match step {
                Step::Stop(reason) => return reason,
                Step::Input(input) => match take(input) {
                    Absorbed::Closed => return StopReason::InputsClosed,
                    Absorbed::Sets(sets) => sets,
                },
            };
            if config.latest_frame_only && !sets.is_empty() {
                // Take in what is already queued without waiting; keep the newest set.
                while let Some(input) = smol::future::poll_once(next_any!()).await {
                    match take(input) {
                        Absorbed::Closed => {
                            inputs_closed = true;
                            break;
                        }
                        Absorbed::Sets(more) => sets.extend(more),
                    }
                }
                stale_frames += keep_newest(&mut sets) as u64;
            }
            for set in sets {
                let Some(pair) = ColorDepth::from_set(set) else {
                    continue;
                };
                let image = &pair.color;
                let Some(intrinsics) = camera else {
                    if frames_without_camera == 0 {
                        tracing::warn!("no {} yet: images skipped", CAMERA_INFO.name);
                    }
                    frames_without_camera += 1;
                    continue;
                };
                if pair.depth_unreadable {
                    tracing::warn!("depth image is not 16UC1 of the stated size: poses unrefined");
                }
                let depth_view = pair.depth();
                match estimator.process_with_depth(image, &intrinsics, depth_view.as_ref()) {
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
            }
            // Colour images the pairing gave up on, skipped as stale or for want of camera
            // info count as dropped.
            health.dropped = sync.dropped[0] + stale_frames + frames_without_camera;
            health.maybe_log();
            if inputs_closed {
                return StopReason::InputsClosed;
            }
        }
    });
    health.finish();
    Ok(stop)
}
