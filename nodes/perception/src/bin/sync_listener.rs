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
use manigraph_msgs::{CameraInfo, HandDetection, Image, ObjectPoseArray, SynchronizedFrame, Time};
use manigraph_perception::sync::{ApproximateSync, SyncConfig};
use manigraph_runtime::registry::{
    CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE, HAND_DETECTION, OBJECT_POSES, SYNCHRONIZED_FRAME,
};
use manigraph_runtime::{Health, RosNode, RosSettings, Shutdown, StopReason, load_config};
use serde::Deserialize;
use smol::stream::StreamExt;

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

enum Event {
    Part(usize, i64, Part),
    Camera(Box<CameraInfo>),
    ReadError(&'static str, String),
    Stop(StopReason),
}

const STREAMS: [&str; 4] = [
    COLOR_IMAGE.name,
    DEPTH_IMAGE.name,
    OBJECT_POSES.name,
    HAND_DETECTION.name,
];

fn nanos(t: &Time) -> i64 {
    i64::from(t.sec) * 1_000_000_000 + i64::from(t.nanosec)
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    match run(Cli::parse()) {
        Ok(reason) => {
            tracing::info!(node = NODE_NAME, ?reason, "stopped");
            ExitCode::SUCCESS
        }
        Err(e) => {
            tracing::error!(node = NODE_NAME, "{e:#}");
            ExitCode::FAILURE
        }
    }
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
            let next_color = async {
                match color.next().await {
                    Some(Ok((m, _))) => Event::Part(0, nanos(&m.header.stamp), Part::Color(m)),
                    Some(Err(e)) => Event::ReadError(STREAMS[0], format!("{e:?}")),
                    None => Event::Stop(StopReason::InputsClosed),
                }
            };
            let next_depth = async {
                match depth.next().await {
                    Some(Ok((m, _))) => Event::Part(1, nanos(&m.header.stamp), Part::Depth(m)),
                    Some(Err(e)) => Event::ReadError(STREAMS[1], format!("{e:?}")),
                    None => Event::Stop(StopReason::InputsClosed),
                }
            };
            let next_poses = async {
                match poses.next().await {
                    Some(Ok((m, _))) => Event::Part(2, nanos(&m.header.stamp), Part::Poses(m)),
                    Some(Err(e)) => Event::ReadError(STREAMS[2], format!("{e:?}")),
                    None => Event::Stop(StopReason::InputsClosed),
                }
            };
            let next_hand = async {
                match hands.next().await {
                    Some(Ok((m, _))) => Event::Part(3, nanos(&m.header.stamp), Part::Hand(m)),
                    Some(Err(e)) => Event::ReadError(STREAMS[3], format!("{e:?}")),
                    None => Event::Stop(StopReason::InputsClosed),
                }
            };
            let next_camera = async {
                match cameras.next().await {
                    Some(Ok((m, _))) => Event::Camera(Box::new(m)),
                    Some(Err(e)) => Event::ReadError(CAMERA_INFO.name, format!("{e:?}")),
                    None => Event::Stop(StopReason::InputsClosed),
                }
            };
            let stop = async { Event::Stop(shutdown.wait().await) };
            let inputs = smol::future::or(
                smol::future::or(next_color, next_depth),
                smol::future::or(next_poses, smol::future::or(next_hand, next_camera)),
            );
            let received = Instant::now();
            let sets = match smol::future::or(stop, inputs).await {
                Event::Stop(reason) => return reason,
                Event::Camera(info) => {
                    camera_info = *info;
                    Vec::new()
                }
                Event::ReadError(topic, e) => {
                    health.errors += 1;
                    tracing::error!("undecodable message on {topic}: {e}");
                    Vec::new()
                }
                Event::Part(stream, stamp, part) => {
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
    health.log();
    Ok(stop)
}
