//! Ctrl-C / SIGTERM as an async event, so a node's loop ends through its normal path and
//! drops its DDS entities (which tells the peers it left) instead of dying mid-write.

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// Why a node's loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    Interrupt,
    Terminate,
    /// The node's inputs ended (e.g. the replay finished).
    InputsClosed,
}

/// Receives the first SIGINT or SIGTERM.
#[derive(Clone)]
pub struct Shutdown {
    receiver: smol::channel::Receiver<StopReason>,
}

impl Shutdown {
    /// Installs the handlers (once per process).
    pub fn install() -> std::io::Result<Self> {
        let mut signals = Signals::new([SIGINT, SIGTERM])?;
        let (sender, receiver) = smol::channel::bounded(4);
        std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                for signal in signals.forever() {
                    let reason = if signal == SIGINT {
                        StopReason::Interrupt
                    } else {
                        StopReason::Terminate
                    };
                    if sender.try_send(reason).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Self { receiver })
    }

    /// Resolves at the first signal.
    pub async fn wait(&self) -> StopReason {
        self.receiver
            .recv()
            .await
            .unwrap_or(StopReason::InputsClosed)
    }

    pub fn requested(&self) -> Option<StopReason> {
        self.receiver.try_recv().ok()
    }
}
