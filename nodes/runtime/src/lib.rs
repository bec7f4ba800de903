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
