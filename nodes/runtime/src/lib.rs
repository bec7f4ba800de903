//! The project's small runtime over `ros2-client`: the topic registry, a node with typed
//! publish/subscribe from that registry, Ctrl-C/SIGTERM shutdown, per-node health counters
//! and typed YAML configuration. Node logic lives elsewhere in plain structs; binaries only
//! wire it to this runtime.

pub mod config;
pub mod erased;
pub mod health;
pub mod node;
pub mod registry;
pub mod shutdown;

pub use config::{ConfigError, RosSettings, load_config};
pub use health::Health;
pub use node::{RosNode, RuntimeError};
pub use registry::{QosPreset, TopicInfo, TopicSpec};
pub use shutdown::{Shutdown, StopReason};

/// What a node's loop gets from one subscription stream.
#[derive(Debug)]
pub enum Input<T> {
    /// A message, already wrapped into the node's own event type.
    Message(T),
    /// A sample that did not decode as the topic's type (wrong size, another type).
    Undecodable { topic: &'static str, reason: String },
    /// The stream ended.
    Closed,
}

/// The next message of a subscription stream (`pin!(subscription.async_stream())`),
/// wrapped by `wrap`.
pub async fn next_input<M, I, E, S, T>(
    stream: &mut std::pin::Pin<&mut S>,
    topic: &'static str,
    wrap: impl FnOnce(M) -> T,
) -> Input<T>
where
    E: std::fmt::Debug,
    S: futures_lite::Stream<Item = Result<(M, I), E>> + ?Sized,
{
    use futures_lite::StreamExt;
    match stream.next().await {
        Some(Ok((message, _info))) => Input::Message(wrap(message)),
        Some(Err(e)) => Input::Undecodable {
            topic,
            reason: format!("{e:?}"),
        },
        None => Input::Closed,
    }
}

/// A node binary's exit: logs why the node stopped (or its error with context) and turns
/// it into the process exit code. Use as `exit_code(NAME, run(Cli::parse()))` in `main`.
pub fn exit_code<E: std::fmt::Display>(
    node: &str,
    outcome: Result<StopReason, E>,
) -> std::process::ExitCode {
    match outcome {
        Ok(reason) => {
            tracing::info!(node, ?reason, "stopped");
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            tracing::error!(node, "{e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Sets up `tracing` for a node binary: `RUST_LOG` filter, logs to stderr (the launcher
/// prefixes each line with the node's name). The default filter hides the DDS stack's own
/// chatter (RustDDS logs its internal teardown at error level, ros2-client logs a matched-
/// subscriber count asked before discovery as an error); `RUST_LOG=info` shows them.
pub fn init_logging() {
    use std::io::IsTerminal;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(
            "info,rustdds=off,ros2_client=error,ros2_client::node=off",
        )
    });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .try_init();
}
