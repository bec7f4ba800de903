//! Publishers and subscriptions of registered topics whose type is chosen at run time (the
//! recorder, the player, `topic_echo`): the message is carried as CDR bytes (with the
//! encapsulation header, as in a bag) and typed inside, through the registry.

use std::future::Future;
use std::pin::Pin;

use manigraph_msgs::RosMessage;
use manigraph_msgs::cdr::{decode, encode};
use manigraph_msgs::topics::{TopicInfo, TopicSpec, TopicVisitor, visit_topic};

use crate::node::{Publisher, RosNode, RuntimeError, Subscription};

type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + 'a>>;

/// A publisher that takes CDR bytes.
pub trait CdrPublisher {
    fn topic(&self) -> TopicInfo;
    fn publish_cdr<'a>(&'a self, data: &'a [u8]) -> BoxFuture<'a, Result<(), String>>;
    /// Matched subscriptions; `node` is the node that made this publisher.
    fn subscription_count(&self, node: &RosNode) -> usize;
}

/// A subscription that yields CDR bytes.
pub trait CdrSubscription {
    fn topic(&self) -> TopicInfo;
    /// The next message as CDR bytes.
    fn next_cdr(&self) -> BoxFuture<'_, Result<Vec<u8>, String>>;
}

struct TypedPublisher<M: RosMessage> {
    spec: TopicSpec<M>,
    publisher: Publisher<M>,
}

impl<M: RosMessage + 'static> CdrPublisher for TypedPublisher<M> {
    fn topic(&self) -> TopicInfo {
        self.spec.info()
    }

    fn publish_cdr<'a>(&'a self, data: &'a [u8]) -> BoxFuture<'a, Result<(), String>> {
        Box::pin(async move {
            let message: M = decode(data, M::TYPE_NAME).map_err(|e| e.to_string())?;
            self.publisher
                .async_publish(message)
                .await
                .map_err(|e| format!("publishing on {}: {e:?}", self.spec.name))
        })
    }

    fn subscription_count(&self, node: &RosNode) -> usize {
        node.subscription_count(&self.publisher)
    }
}

struct TypedSubscription<M: RosMessage> {
    spec: TopicSpec<M>,
    subscription: Subscription<M>,
}

impl<M: RosMessage + 'static> TypedSubscription<M> {
    async fn next(&self) -> Result<M, String> {
        self.subscription
            .async_take()
            .await
            .map(|(message, _info)| message)
            .map_err(|e| format!("undecodable message on {}: {e:?}", self.spec.name))
    }
}

impl<M: RosMessage + 'static> CdrSubscription for TypedSubscription<M> {
    fn topic(&self) -> TopicInfo {
        self.spec.info()
    }

    fn next_cdr(&self) -> BoxFuture<'_, Result<Vec<u8>, String>> {
        Box::pin(async move {
            let message = self.next().await?;
            encode(&message, M::TYPE_NAME).map_err(|e| e.to_string())
        })
    }
}

struct MakePublisher<'n>(&'n mut RosNode);

impl TopicVisitor for MakePublisher<'_> {
    type Output = Result<Box<dyn CdrPublisher>, RuntimeError>;
    fn visit<M: RosMessage + Send + Sync + 'static>(self, spec: TopicSpec<M>) -> Self::Output {
        let publisher = self.0.publisher(spec)?;
        Ok(Box::new(TypedPublisher { spec, publisher }))
    }
}

struct MakeSubscription<'n>(&'n mut RosNode);

impl TopicVisitor for MakeSubscription<'_> {
    type Output = Result<Box<dyn CdrSubscription>, RuntimeError>;
    fn visit<M: RosMessage + Send + Sync + 'static>(self, spec: TopicSpec<M>) -> Self::Output {
        let subscription = self.0.subscription(spec)?;
        Ok(Box::new(TypedSubscription { spec, subscription }))
    }
}

fn unregistered(topic: &str) -> RuntimeError {
    RuntimeError::Settings(format!(
        "topic {topic} is not registered (known: {})",
        manigraph_msgs::topics::topics()
            .iter()
            .map(|t| t.name)
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

impl RosNode {
    /// A CDR publisher on the registered topic `name`.
    pub fn cdr_publisher(&mut self, name: &str) -> Result<Box<dyn CdrPublisher>, RuntimeError> {
        visit_topic(name, MakePublisher(self)).unwrap_or_else(|| Err(unregistered(name)))
    }

    /// A CDR subscription on the registered topic `name`.
    pub fn cdr_subscription(
        &mut self,
        name: &str,
    ) -> Result<Box<dyn CdrSubscription>, RuntimeError> {
        visit_topic(name, MakeSubscription(self)).unwrap_or_else(|| Err(unregistered(name)))
    }
}
