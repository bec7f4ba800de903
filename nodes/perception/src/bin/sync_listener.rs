//! `sync_listener`: pairs colour, depth, object poses and hand detections by capture stamp
//! (approximate time, configurable slop and queue) and publishes one `SynchronizedFrame`
//! per matched set on `/synchronized_frame`, with the latest camera info. Counts what it
//! drops (health log). `main` only sets up; `run` loops over typed events.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use manigraph_msgs::{CameraInfo, HandDetection, Image, ObjectPoseArray, SynchronizedFrame};
use manigraph_perception::sync::{ApproximateSync, SyncConfig};
use manigraph_runtime::registry::{
    CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE, HAND_DETECTION, OBJECT_POSES, SYNCHRONIZED_FRAME,
};
use manigraph_runtime::{
    Health, Input, RosNode, RosSettings, Shutdown, StopReason, load_config, next_input,
};
use serde::Deserialize;

const NODE_NAME: &str = "sync_listener";

#[derive(Parser)]
#[command(about = "Synchronise colour, depth, object poses and hand detections by stamp")]
struct Cli {
    /// YAML config (`ros:`, `sync:`).
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    sync: SyncConfig,
}

/// One message of a synchronised stream (the stream index is its position here).
enum Part {
    Color(Image),
    Depth(Image),
    Poses(ObjectPoseArray),
    Hand(HandDetection),
}

/// What the loop reacts to.
enum Incoming {
    Part(usize, i64, Part),
    Camera(Box<CameraInfo>),
}

enum Step {
    Input(Input<Incoming>),
    Stop(StopReason),
}

const STREAMS: [&str; 4] = [
    COLOR_IMAGE.name,
    DEPTH_IMAGE.name,
    OBJECT_POSES.name,
    HAND_DETECTION.name,
];

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let config: NodeConfig = load_config(cli.config.as_deref())?;
    let mut sync: ApproximateSync<Part> = ApproximateSync::new(STREAMS.len(), config.sync);
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let frames_out = node.publisher(SYNCHRONIZED_FRAME)?;
    let color_in = node.subscription(COLOR_IMAGE)?;
    let depth_in = node.subscription(DEPTH_IMAGE)?;
    let poses_in = node.subscription(OBJECT_POSES)?;
    let hand_in = node.subscription(HAND_DETECTION)?;
    let camera_in = node.subscription(CAMERA_INFO)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());
    let mut camera_info = CameraInfo::default();
    let mut warned_no_camera = false;

    let stop = smol::block_on(async {
        let mut color = pin!(color_in.async_stream());
        let mut depth = pin!(depth_in.async_stream());
        let mut poses = pin!(poses_in.async_stream());
        let mut hands = pin!(hand_in.async_stream());
        let mut cameras = pin!(camera_in.async_stream());
        loop {
            let inputs = smol::future::or(
                smol::future::or(
                    next_input(&mut color, STREAMS[0], |m: Image| {
                        Incoming::Part(0, m.header.stamp.to_nanos(), Part::Color(m))
                    }),
                    next_input(&mut depth, STREAMS[1], |m: Image| {
                        Incoming::Part(1, m.header.stamp.to_nanos(), Part::Depth(m))
                    }),
                ),
                smol::future::or(
                    next_input(&mut poses, STREAMS[2], |m: ObjectPoseArray| {
                        Incoming::Part(2, m.header.stamp.to_nanos(), Part::Poses(m))
                    }),
                    smol::future::or(
                        next_input(&mut hands, STREAMS[3], |m: HandDetection| {
                            Incoming::Part(3, m.header.stamp.to_nanos(), Part::Hand(m))
                        }),
                        next_input(&mut cameras, CAMERA_INFO.name, |m| {
                            Incoming::Camera(Box::new(m))
                        }),
                    ),
                ),
            );
            let step = smol::future::or(async { Step::Stop(shutdown.wait().await) }, async {
                Step::Input(inputs.await)
            });
            // Latency counts from the arrival of the input, not from the start of the wait.
            let step = step.await;
            let received = Instant::now();
            let sets = match step {
                Step::Stop(reason) => return reason,
                Step::Input(Input::Closed) => return StopReason::InputsClosed,
                Step::Input(Input::Undecodable { topic, reason }) => {
                    health.errors += 1;
                    tracing::error!("undecodable message on {topic}: {reason}");
                    Vec::new()
                }
                Step::Input(Input::Message(Incoming::Camera(info))) => {
                    camera_info = *info;
                    Vec::new()
                }
                Step::Input(Input::Message(Incoming::Part(stream, stamp, part))) => {
                    health.received += 1;
                    sync.push(stream, stamp, part)
                }
            };
            for set in sets {
                let mut frame = SynchronizedFrame {
                    camera_info: camera_info.clone(),
                    ..SynchronizedFrame::default()
                };
                for (_, part) in set {
                    match part {
                        Part::Color(m) => {
                            frame.header = m.header.clone();
                            frame.color = m;
                        }
                        Part::Depth(m) => frame.depth = m,
                        Part::Poses(m) => frame.object_poses = m,
                        Part::Hand(m) => frame.hand = m,
                    }
                }
                if camera_info.p[0] == 0.0 && !warned_no_camera {
                    tracing::warn!(
                        "no {} received yet: frames carry an empty one",
                        CAMERA_INFO.name
                    );
                    warned_no_camera = true;
                }
                match frames_out.async_publish(frame).await {
                    Ok(()) => health.published += 1,
                    Err(e) => {
                        health.errors += 1;
                        tracing::warn!("publishing a synchronised frame failed: {e:?}");
                    }
                }
                health.record_latency(received.elapsed());
            }
            health.dropped = sync.dropped.iter().sum();
            health.maybe_log();
        }
    });
    for (stream, dropped) in STREAMS.iter().zip(&sync.dropped) {
        tracing::info!(stream, dropped, "unmatched messages");
    }
    health.finish();
    Ok(stop)
}
