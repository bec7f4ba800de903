//! `scene_graph_replay`: publishes a dataset's scene graphs on `/scene_graph`. `main` only
//! sets up; `run` loops over the schedule and stops on Ctrl-C/SIGTERM or at the end.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use clap::Parser;
use manigraph_runtime::registry::SCENE_GRAPH;
use manigraph_runtime::{Health, RosNode, RosSettings, Shutdown, StopReason, load_config};
use manigraph_scene_graph_replay::{Replay, ReplayConfig};
use serde::Deserialize;

const NODE_NAME: &str = "scene_graph_replay";

#[derive(Parser)]
#[command(about = "Publish a dataset's scene graphs on /scene_graph")]
struct Cli {
    /// YAML config (`ros:` and `replay:` sections); defaults without it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override `replay.rate_hz` (0: no pacing).
    #[arg(long)]
    rate_hz: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    replay: ReplayConfig,
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let mut config: NodeConfig = load_config(cli.config.as_deref())?;
    if let Some(rate) = cli.rate_hz {
        config.replay.rate_hz = rate;
    }
    let replay = Replay::new(&config.replay).context("loading the replay source")?;
    tracing::info!(graphs = replay.items.len(), "replay loaded");
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let publisher = node.publisher(SCENE_GRAPH)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());
    let settings = &config.replay;

    let stop = smol::block_on(async {
        // Reliable transient-local keeps only the last 100 graphs for late joiners: wait
        // for the subscribers so none of the replay is lost.
        let wait_start = Instant::now();
        let wait_timeout = Duration::from_secs_f64(settings.wait_timeout_s.max(0.0));
        while node.subscription_count(&publisher) < settings.wait_for_subscribers {
            if let Some(reason) = shutdown.requested() {
                return reason;
            }
            if wait_start.elapsed() >= wait_timeout {
                tracing::warn!(
                    wanted = settings.wait_for_subscribers,
                    matched = node.subscription_count(&publisher),
                    "subscribers did not match in time; publishing anyway"
                );
                break;
            }
            smol::Timer::after(Duration::from_millis(20)).await;
        }
        let start = Instant::now();
        let start_ns = wall_clock_ns();
        let mut last_stamp_ns = i64::MIN;
        let mut pass = 0u32;
        loop {
            for index in 0..replay.items.len() {
                let due = start + replay.items[index].offset + replay.pass_duration * pass;
                if let Some(reason) = sleep_until(due, &shutdown).await {
                    return reason;
                }
                // As fast as possible: stamp with the clock, strictly increasing, so the
                // predictor never sees two graphs of one recording at the same time.
                let stamp_ns = if settings.rate_hz > 0.0 || settings.recorded_timing {
                    replay.stamp_ns(index, pass, start_ns)
                } else {
                    wall_clock_ns().max(last_stamp_ns + 1)
                };
                last_stamp_ns = stamp_ns;
                let message = replay.message(index, pass, stamp_ns);
                match publisher.async_publish(message).await {
                    Ok(()) => health.published += 1,
                    Err(e) => {
                        health.errors += 1;
                        tracing::warn!("publishing graph {index} failed: {e:?}");
                    }
                }
                health.maybe_log();
            }
            if !settings.r#loop {
                break;
            }
            pass += 1;
        }
        tracing::info!(published = health.published, "replay finished");
        let linger = Instant::now() + Duration::from_secs_f64(settings.linger_s.max(0.0));
        sleep_until(linger, &shutdown)
            .await
            .unwrap_or(StopReason::InputsClosed)
    });
    health.finish();
    Ok(stop)
}

fn wall_clock_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0)
}

/// Sleeps until `due`, or returns early with the stop reason of a signal.
async fn sleep_until(due: Instant, shutdown: &Shutdown) -> Option<StopReason> {
    if let Some(reason) = shutdown.requested() {
        return Some(reason);
    }
    if due <= Instant::now() {
        return None;
    }
    smol::future::or(async { Some(shutdown.wait().await) }, async {
        smol::Timer::at(due).await;
        None
    })
    .await
}
