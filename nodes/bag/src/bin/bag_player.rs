//! `bag_player`: replays a rosbag2 MCAP bag (ours or any rosbag2 writer's) onto the
//! registered topics, at the recorded timing scaled by `--rate`, optionally looping and
//! restricted to some topics. Messages of unregistered topics or of another type than the
//! registry's are skipped with a logged reason.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Parser;
use manigraph_bag::BagReader;
use manigraph_runtime::erased::CdrPublisher;
use manigraph_runtime::{Health, RosNode, RosSettings, Shutdown, StopReason, load_config};
use serde::Deserialize;

const NODE_NAME: &str = "bag_player";

#[derive(Parser)]
#[command(about = "Replay a rosbag2 MCAP bag onto the registered topics")]
struct Cli {
    /// Bag folder (with metadata.yaml) or a .mcap file.
    bag: PathBuf,
    /// YAML config (`ros:`, `rate:`, `loop:`, `topics:`, `wait_for_subscribers:`, ...).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Time scale: 2 plays twice as fast; 0 as fast as possible.
    #[arg(long)]
    rate: Option<f64>,
    /// Start again at the end.
    #[arg(long = "loop")]
    looping: bool,
    /// Only these topics.
    #[arg(long, num_args = 1..)]
    topics: Option<Vec<String>>,
    /// Wait for this many subscribers on every played topic first.
    #[arg(long)]
    wait_for_subscribers: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct PlayerConfig {
    ros: RosSettings,
    /// Time scale: 2 plays twice as fast; 0 as fast as possible.
    rate: f64,
    r#loop: bool,
    /// Only these topics (empty: every registered topic in the bag).
    topics: Vec<String>,
    /// Wait for this many subscribers on every played topic before the first message.
    wait_for_subscribers: usize,
    /// Give up waiting after this many seconds.
    wait_timeout_s: f64,
    /// Seconds to stay up after the last message (reliable delivery).
    linger_s: f64,
}

impl Default for PlayerConfig {
    fn default() -> Self {
        Self {
            ros: RosSettings::default(),
            rate: 1.0,
            r#loop: false,
            topics: Vec::new(),
            wait_for_subscribers: 0,
            wait_timeout_s: 10.0,
            linger_s: 1.0,
        }
    }
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let mut config: PlayerConfig = load_config(cli.config.as_deref())?;
    if let Some(rate) = cli.rate {
        config.rate = rate;
    }
    config.r#loop |= cli.looping;
    if let Some(topics) = cli.topics {
        config.topics = topics;
    }
    if let Some(n) = cli.wait_for_subscribers {
        config.wait_for_subscribers = n;
    }
    anyhow::ensure!(
        config.rate >= 0.0 && config.rate.is_finite(),
        "rate must be >= 0, got {}",
        config.rate
    );
    let reader = BagReader::open(&cli.bag)?;
    let all = reader.messages()?;
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());

    // One publisher per played topic; what cannot be played is said once and skipped.
    let mut publishers: Vec<Box<dyn CdrPublisher>> = Vec::new();
    let mut messages = Vec::new();
    let mut skipped: Vec<String> = Vec::new();
    for message in all {
        if !config.topics.is_empty() && !config.topics.contains(&message.topic) {
            continue;
        }
        let index = match publishers
            .iter()
            .position(|p| p.topic().name == message.topic)
        {
            Some(index) => index,
            None => {
                if skipped.contains(&message.topic) {
                    continue;
                }
                let Some(info) = manigraph_msgs::topics::topic(&message.topic) else {
                    tracing::warn!(topic = %message.topic, "not a registered topic: skipped");
                    skipped.push(message.topic);
                    continue;
                };
                if info.type_name != message.type_name {
                    tracing::warn!(
                        topic = %message.topic,
                        "bag type {} is not the registered {}: skipped",
                        message.type_name,
                        info.type_name
                    );
                    skipped.push(message.topic);
                    continue;
                }
                publishers.push(node.cdr_publisher(info.name)?);
                publishers.len() - 1
            }
        };
        messages.push((index, message));
    }
    anyhow::ensure!(
        !messages.is_empty(),
        "{}: nothing to play",
        cli.bag.display()
    );
    tracing::info!(
        messages = messages.len(),
        topics = publishers.len(),
        "bag loaded"
    );
    let first_ns = messages.first().map_or(0, |(_, m)| m.log_time_ns);
    let span_ns = messages.last().map_or(0, |(_, m)| m.log_time_ns) - first_ns;

    let stop = smol::block_on(async {
        let wait_start = Instant::now();
        while publishers
            .iter()
            .any(|p| node_subscribers(&node, p.as_ref()) < config.wait_for_subscribers)
        {
            if let Some(reason) = shutdown.requested() {
                return reason;
            }
            if wait_start.elapsed() > Duration::from_secs_f64(config.wait_timeout_s.max(0.0)) {
                tracing::warn!("subscribers did not match in time; playing anyway");
                break;
            }
            smol::Timer::after(Duration::from_millis(20)).await;
        }
        let start = Instant::now();
        let mut pass = 0u32;
        loop {
            for (index, message) in &messages {
                if config.rate > 0.0 {
                    let offset_ns = (message.log_time_ns - first_ns) as f64
                        + f64::from(pass) * (span_ns as f64 + 1e8);
                    let due = start + Duration::from_secs_f64(offset_ns / 1e9 / config.rate);
                    if due > Instant::now() {
                        let wait = smol::future::or(async { Some(shutdown.wait().await) }, async {
                            smol::Timer::at(due).await;
                            None
                        });
                        if let Some(reason) = wait.await {
                            return reason;
                        }
                    }
                }
                if let Some(reason) = shutdown.requested() {
                    return reason;
                }
                match publishers[*index].publish_cdr(&message.data).await {
                    Ok(()) => health.published += 1,
                    Err(e) => {
                        health.errors += 1;
                        tracing::error!(topic = %message.topic, "{e}");
                    }
                }
                health.maybe_log();
            }
            if !config.r#loop {
                break;
            }
            pass += 1;
        }
        tracing::info!(published = health.published, "bag played");
        let linger = smol::Timer::after(Duration::from_secs_f64(config.linger_s.max(0.0)));
        smol::future::or(async { shutdown.wait().await }, async {
            linger.await;
            StopReason::InputsClosed
        })
        .await
    });
    health.finish();
    Ok(stop)
}

fn node_subscribers(node: &RosNode, publisher: &dyn CdrPublisher) -> usize {
    publisher.subscription_count(node)
}
