//! One ROS 2 node over `ros2-client`: a DDS participant (domain and localhost-only from the
//! settings), the node's spinner on its own thread (without it the node is invisible to
//! `ros2 node list` and to graph queries), and typed publishers/subscriptions made from the
//! registry, with the same QoS object for the topic and the reader/writer.

use std::net::Ipv4Addr;
use std::time::Duration;

use manigraph_msgs::RosMessage;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions};

use crate::config::RosSettings;
use crate::registry::TopicSpec;

pub use ros2_client::{Publisher, Subscription};

#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error("invalid ROS settings: {0}")]
    Settings(String),
    #[error("cannot create the DDS participant on domain {domain}: {reason}")]
    Participant { domain: u16, reason: String },
    #[error("cannot create node {node}: {reason}")]
    Node { node: String, reason: String },
    #[error("cannot create {what} on {topic}: {reason}")]
    Endpoint {
        what: &'static str,
        topic: &'static str,
        reason: String,
    },
    #[error("cannot start the spinner of {node}: {reason}")]
    Spinner { node: String, reason: String },
}

/// A running ROS 2 node. Dropping it stops the spinner and leaves the DDS domain.
pub struct RosNode {
    name: String,
    domain: u16,
    node: Node,
    spinner: Option<std::thread::JoinHandle<()>>,
}

impl RosNode {
    /// Creates the participant and the node `/<name>` and starts its spinner.
    pub fn new(name: &str, settings: &RosSettings) -> Result<Self, RuntimeError> {
        let domain = settings.domain_id().map_err(RuntimeError::Settings)?;
        let mut builder = DomainParticipantBuilder::new(domain);
        if settings.localhost_only() {
            builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
        }
        let participant = builder.build().map_err(|e| RuntimeError::Participant {
            domain,
            reason: e.to_string(),
        })?;
        let context = Context::from_domain_participant(participant).map_err(|e| {
            RuntimeError::Participant {
                domain,
                reason: e.to_string(),
            }
        })?;
        let node_error = |reason: String| RuntimeError::Node {
            node: name.to_owned(),
            reason,
        };
        let node_name = NodeName::new("/", name).map_err(|e| node_error(format!("{e:?}")))?;
        let mut node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(true))
            .map_err(|e| node_error(format!("{e:?}")))?;
        let spinner = node.spinner().map_err(|e| RuntimeError::Spinner {
            node: name.to_owned(),
            reason: e.to_string(),
        })?;
        let node_label = name.to_owned();
        let spinner = std::thread::Builder::new()
            .name(format!("{name}-spinner"))
            .spawn(move || {
                if let Err(e) = smol::block_on(spinner.spin()) {
                    tracing::warn!(node = %node_label, "spinner ended: {e}");
                }
            })
            .map_err(|e| RuntimeError::Spinner {
                node: name.to_owned(),
                reason: e.to_string(),
            })?;
        tracing::info!(
            node = name,
            domain,
            localhost_only = settings.localhost_only(),
            "node started"
        );
        Ok(Self {
            name: name.to_owned(),
            domain,
            node,
            spinner: Some(spinner),
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn domain(&self) -> u16 {
        self.domain
    }

    fn topic<M: RosMessage>(
        &self,
        spec: TopicSpec<M>,
        what: &'static str,
    ) -> Result<ros2_client::dds::rustdds::Topic, RuntimeError> {
        let endpoint_error = |reason: String| RuntimeError::Endpoint {
            what,
            topic: spec.name,
            reason,
        };
        let (namespace, base) = spec
            .name
            .rsplit_once('/')
            .map(|(ns, base)| (if ns.is_empty() { "/" } else { ns }, base))
            .ok_or_else(|| endpoint_error("topic name is not absolute".into()))?;
        let name = Name::new(namespace, base).map_err(|e| endpoint_error(format!("{e:?}")))?;
        self.node
            .create_topic(
                &name,
                MessageTypeName::new(M::PACKAGE, M::NAME),
                &crate::registry::qos_profile(spec.qos),
            )
            .map_err(|e| endpoint_error(e.to_string()))
    }

    pub fn publisher<M: RosMessage>(
        &mut self,
        spec: TopicSpec<M>,
    ) -> Result<Publisher<M>, RuntimeError> {
        let topic = self.topic(spec, "publisher")?;
        self.node
            .create_publisher(&topic, Some(crate::registry::qos_profile(spec.qos)))
            .map_err(|e| RuntimeError::Endpoint {
                what: "publisher",
                topic: spec.name,
                reason: e.to_string(),
            })
    }

    pub fn subscription<M: RosMessage + 'static>(
        &mut self,
        spec: TopicSpec<M>,
    ) -> Result<Subscription<M>, RuntimeError> {
        let topic = self.topic(spec, "subscription")?;
        self.node
            .create_subscription(&topic, Some(crate::registry::qos_profile(spec.qos)))
            .map_err(|e| RuntimeError::Endpoint {
                what: "subscription",
                topic: spec.name,
                reason: e.to_string(),
            })
    }

    /// Waits until `publisher` has at least `count` matched subscriptions, or `timeout`.
    /// Returns whether they matched.
    pub fn wait_for_subscribers<M: serde::Serialize>(
        &self,
        publisher: &Publisher<M>,
        count: usize,
        timeout: Duration,
    ) -> bool {
        let start = std::time::Instant::now();
        while publisher.get_subscription_count(&self.node) < count {
            if start.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        true
    }

    pub fn subscription_count<M: serde::Serialize>(&self, publisher: &Publisher<M>) -> usize {
        publisher.get_subscription_count(&self.node)
    }
}

impl Drop for RosNode {
    fn drop(&mut self) {
        tracing::info!(node = %self.name, "node leaving the domain");
        // The spinner ends when the node drops its stop channel; join it after the fields
        // go, which Rust does after this body, so detach instead of blocking here.
        if let Some(handle) = self.spinner.take() {
            drop(handle);
        }
    }
}
