//! `ground_truth_detections`: a TEST SOURCE of detections. For every colour image it looks
//! up the generator's ground truth of that capture stamp (`manigraph synth` wrote it beside
//! the bag) and publishes the object poses and the hand detection, with configurable noise
//! and dropped frames, through the same topics and types as `dope_pose` and `hand_box`.
//! It stands in for trained networks; it is never a perception result.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use manigraph_msgs::Image;
use manigraph_runtime::registry::{COLOR_IMAGE, HAND_DETECTION, OBJECT_POSES};
use manigraph_runtime::{
    Health, Input, RosNode, RosSettings, Shutdown, StopReason, load_config, next_input,
};
use manigraph_synth::{DemoTruth, GroundTruthDetector, NoiseConfig};
use serde::Deserialize;

const NODE_NAME: &str = "ground_truth_detections";

#[derive(Parser)]
#[command(about = "Test source: publish the generator's ground truth as detections")]
struct Cli {
    /// YAML config (`ros:`, `truth:`, `detections:`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Ground truth of the bag being played (`<recording>.truth.json`; overrides `truth`).
    #[arg(long)]
    truth: Option<PathBuf>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    truth: Option<PathBuf>,
    detections: NoiseConfig,
}

enum Step {
    Input(Input<Image>),
    Stop(StopReason),
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let config: NodeConfig = load_config(cli.config.as_deref())?;
    let truth_path = cli
        .truth
        .or(config.truth)
        .context("no ground truth: pass --truth FILE or set `truth:` in the config")?;
    let truth = DemoTruth::load(&truth_path)?;
    tracing::info!(
        truth = %truth_path.display(),
        recording = %truth.recording_id,
        frames = truth.frames.len(),
        "test source of detections (ground truth + noise), not a network"
    );
    let mut detector = GroundTruthDetector::new(truth, config.detections)?;
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let poses_out = node.publisher(OBJECT_POSES)?;
    let hand_out = node.publisher(HAND_DETECTION)?;
    let images_in = node.subscription(COLOR_IMAGE)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());

    let stop = smol::block_on(async {
        let mut images = pin!(images_in.async_stream());
        loop {
            let step = smol::future::or(async { Step::Stop(shutdown.wait().await) }, async {
                Step::Input(next_input(&mut images, COLOR_IMAGE.name, |m: Image| m).await)
            });
            // Latency counts from the arrival of the input, not from the start of the wait.
            let step = step.await;
            let received = Instant::now();
            let image = match step {
                Step::Stop(reason) => return reason,
                Step::Input(Input::Closed) => return StopReason::InputsClosed,
                Step::Input(Input::Undecodable { topic, reason }) => {
                    health.errors += 1;
                    tracing::error!("undecodable message on {topic}: {reason}");
                    continue;
                }
                Step::Input(Input::Message(image)) => image,
            };
            health.received += 1;
            match detector.process(&image.header.stamp, &image.header.frame_id) {
                Ok(Some(detections)) => {
                    let sent = match poses_out.async_publish(detections.objects).await {
                        Ok(()) => hand_out
                            .async_publish(detections.hand)
                            .await
                            .map_err(|e| format!("{e:?}")),
                        Err(e) => Err(format!("{e:?}")),
                    };
                    match sent {
                        Ok(()) => health.published += 1,
                        Err(e) => {
                            health.errors += 1;
                            tracing::warn!("publishing detections failed: {e}");
                        }
                    }
                }
                Ok(None) => health.dropped += 1,
                Err(e) => {
                    health.errors += 1;
                    tracing::error!("{e}");
                }
            }
            health.record_latency(received.elapsed());
            health.maybe_log();
        }
    });
    health.finish();
    Ok(stop)
}
