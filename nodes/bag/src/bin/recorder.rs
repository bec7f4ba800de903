//! `recorder`: records registered topics into a rosbag2 MCAP bag (with `metadata.yaml`).
//! `main` only sets up; the loop takes messages from every subscription until Ctrl-C,
//! SIGTERM, the duration or the message limit, then finishes the bag.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use clap::Parser;
use manigraph_bag::{BagTopic, BagWriter};
use manigraph_runtime::{Health, RosNode, RosSettings, Shutdown, StopReason, load_config};
use serde::Deserialize;

const NODE_NAME: &str = "recorder";

#[derive(Parser)]
#[command(about = "Record registered topics into a rosbag2 MCAP bag")]
struct Cli {
    /// YAML config (`ros:`, `topics:`, `output:`, `duration_s:`, `max_messages:`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Bag folder to create (overrides `output`).
    #[arg(long, short)]
    output: Option<PathBuf>,
    /// Topics to record (override `topics`).
    #[arg(long, num_args = 1..)]
    topics: Option<Vec<String>>,
    /// Record every registered topic.
    #[arg(long, conflicts_with = "topics")]
    all: bool,
    /// Stop after this many messages (overrides `max_messages`).
    #[arg(long)]
    max_messages: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RecorderConfig {
    ros: RosSettings,
    /// Registered topic names to record.
    topics: Vec<String>,
    /// Bag folder to create.
    output: Option<PathBuf>,
    /// Stop after this many seconds (0: until stopped).
    duration_s: f64,
    /// Stop after this many messages (0: no limit).
    max_messages: u64,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            ros: RosSettings::default(),
            topics: vec!["/scene_graph".into(), "/action_prediction".into()],
            output: None,
            duration_s: 0.0,
            max_messages: 0,
        }
    }
}

enum Event {
    Message { topic: &'static str, data: Vec<u8> },
    ReadError(String),
    Stop(StopReason),
    Deadline,
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let mut config: RecorderConfig = load_config(cli.config.as_deref())?;
    if let Some(output) = cli.output {
        config.output = Some(output);
    }
    if let Some(topics) = cli.topics {
        config.topics = topics;
    }
    if cli.all {
        config.topics = manigraph_msgs::topics::topics()
            .iter()
            .map(|t| t.name.to_owned())
            .collect();
    }
    if let Some(max) = cli.max_messages {
        config.max_messages = max;
    }
    let output = config
        .output
        .clone()
        .context("no output bag folder: give --output or `output:` in the config")?;
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let mut subscriptions = Vec::new();
    let mut writer = BagWriter::create(&output)?;
    for name in &config.topics {
        let subscription = node.cdr_subscription(name)?;
        let info = subscription.topic();
        writer.add_topic(BagTopic::new(info.name, info.type_name, info.qos))?;
        subscriptions.push(subscription);
    }
    tracing::info!(bag = %output.display(), topics = ?config.topics, "recording");
    let mut health = Health::new(NODE_NAME, config.ros.health_period());
    let deadline = (config.duration_s > 0.0)
        .then(|| Instant::now() + Duration::from_secs_f64(config.duration_s));

    let executor = smol::LocalExecutor::new();
    let (sender, receiver) = smol::channel::unbounded::<Event>();
    for subscription in subscriptions {
        let sender = sender.clone();
        executor
            .spawn(async move {
                let topic = subscription.topic().name;
                loop {
                    let event = match subscription.next_cdr().await {
                        Ok(data) => Event::Message { topic, data },
                        Err(e) => Event::ReadError(e),
                    };
                    if sender.send(event).await.is_err() {
                        break;
                    }
                }
            })
            .detach();
    }
    let stop = smol::block_on(executor.run(async {
        loop {
            let message = async {
                receiver
                    .recv()
                    .await
                    .unwrap_or(Event::Stop(StopReason::InputsClosed))
            };
            let stop = async { Event::Stop(shutdown.wait().await) };
            let timeout = async {
                match deadline {
                    Some(at) => smol::Timer::at(at).await,
                    None => smol::Timer::never().await,
                };
                Event::Deadline
            };
            match smol::future::or(stop, smol::future::or(message, timeout)).await {
                Event::Message { topic, data } => {
                    health.received += 1;
                    match writer.write(topic, now_ns(), &data) {
                        Ok(()) => health.published += 1,
                        Err(e) => {
                            health.errors += 1;
                            tracing::error!("{e}");
                        }
                    }
                    if config.max_messages > 0 && health.published >= config.max_messages {
                        return StopReason::InputsClosed;
                    }
                }
                Event::ReadError(e) => {
                    health.dropped += 1;
                    tracing::error!("{e}");
                }
                Event::Stop(reason) => return reason,
                Event::Deadline => return StopReason::InputsClosed,
            }
            health.maybe_log();
        }
    }));
    let metadata = writer.finish()?;
    tracing::info!(
        bag = %output.display(),
        messages = metadata.rosbag2_bagfile_information.message_count,
        "bag written"
    );
    health.finish();
    Ok(stop)
}
