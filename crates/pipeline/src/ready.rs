//! The readiness handshake: "my ports exist, send me data".
//!
//! iceoryx2 services keep no history here (`history_size(0)`), so a sample published before a
//! subscriber exists is gone for that subscriber. A supervisor therefore starts the nodes that
//! consume, waits until each has said it is ready, and only then starts the source. A node
//! says so by publishing a [`ReadySignal`] with its name on the control service
//! `<prefix>/ready` (and ringing the event service of the same name); the supervisor's
//! [`ReadyWatch`] subscribed *before* it started any node, so no signal can be missed, and it
//! sleeps on the event listener rather than polling files.
//!
//! The control service is not a [`crate::Topic`]: it carries no data of the run, is never
//! recorded and is not replayed.

use std::collections::BTreeSet;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::{ZeroCopySend, ipc};

use crate::error::{Error, Result};
use crate::transport::{Bus, NodeContext};
use crate::wire::wire_struct;

/// Suffix of the control service (`<prefix>/ready`).
pub const READY_SERVICE: &str = "ready";

/// Longest node name a [`ReadySignal`] carries (iceoryx2 node names are shorter in practice).
pub const READY_NAME_BYTES: usize = 64;

wire_struct! {
    /// One node's "my ports exist" on `<prefix>/ready`.
    type_name = "hoapimit.ReadySignal";
    pub struct ReadySignal {
        /// Process id of the node.
        pub pid: u32,
        /// Bytes of `name` in use.
        pub name_len: u32,
        /// The node's name, UTF-8, zero-padded.
        pub name: [u8; READY_NAME_BYTES],
    }
}

impl ReadySignal {
    /// The signal of node `name` (cut to [`READY_NAME_BYTES`] bytes at a char boundary).
    pub fn new(name: &str) -> Self {
        let mut end = name.len().min(READY_NAME_BYTES);
        while !name.is_char_boundary(end) {
            end -= 1;
        }
        let mut s = Self {
            pid: std::process::id(),
            name_len: end as u32,
            ..Self::default()
        };
        s.name[..end].copy_from_slice(&name.as_bytes()[..end]);
        s
    }

    /// The node's name (`None` if the bytes are not UTF-8).
    pub fn name(&self) -> Option<&str> {
        let n = (self.name_len as usize).min(READY_NAME_BYTES);
        std::str::from_utf8(&self.name[..n]).ok()
    }
}

/// A node's sending end of the handshake. Keep it alive until the run ends: a sample is
/// delivered from its publisher's memory.
pub struct ReadyPort {
    name: String,
    service: String,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, ReadySignal, ()>,
    notifier: Notifier<ipc::Service>,
}

impl std::fmt::Debug for ReadyPort {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReadyPort")
            .field("node", &self.name)
            .field("service", &self.service)
            .finish_non_exhaustive()
    }
}

impl ReadyPort {
    /// Says "ready" for the node this port was made by. Returns how many watchers got it.
    pub fn signal(&self) -> Result<usize> {
        let delivered = self
            .publisher
            .send_copy(ReadySignal::new(&self.name))
            .map_err(|e| Error::ipc("send", &self.service, e))?;
        self.notifier
            .notify()
            .map_err(|e| Error::ipc("notify", &self.service, e))?;
        Ok(delivered)
    }
}

impl NodeContext {
    /// This node's end of the readiness handshake (see [`crate::ReadyWatch`]).
    pub fn ready_port(&self) -> Result<ReadyPort> {
        let service = self.bus().control_service_name(READY_SERVICE);
        let publisher = self
            .pubsub_service_named::<ReadySignal>(&service, ready_ports(self.bus()))?
            .publisher_builder()
            .create()
            .map_err(|e| Error::ipc("create publisher", &service, e))?;
        let notifier = self
            .event_service_with(&service, ready_ports(self.bus()))?
            .notifier_builder()
            .create()
            .map_err(|e| Error::ipc("create notifier", &service, e))?;
        Ok(ReadyPort {
            name: self.name().to_string(),
            service,
            publisher,
            notifier,
        })
    }
}

/// Every node of a run publishes on the control service: up to `max_nodes` senders.
fn ready_ports(bus: &Bus) -> usize {
    bus.config().max_nodes
}

/// The supervisor's end of the handshake: which nodes have said they are ready.
pub struct ReadyWatch {
    service: String,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, ReadySignal, ()>,
    listener: Listener<ipc::Service>,
    ready: BTreeSet<String>,
    // Declared last: the ports above must drop before their node.
    _node: NodeContext,
}

impl std::fmt::Debug for ReadyWatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReadyWatch")
            .field("service", &self.service)
            .field("ready", &self.ready)
            .finish_non_exhaustive()
    }
}

impl ReadyWatch {
    fn drain(&mut self) -> Result<()> {
        while let Some(s) = self
            .subscriber
            .receive()
            .map_err(|e| Error::ipc("receive", &self.service, e))?
        {
            if let Some(name) = s.name() {
                self.ready.insert(name.to_string());
            }
        }
        Ok(())
    }

    /// Whether `name` has said it is ready (reads what has arrived, never waits).
    pub fn is_ready(&mut self, name: &str) -> Result<bool> {
        self.drain()?;
        Ok(self.ready.contains(name))
    }

    /// Of `names`, those not ready yet (reads what has arrived, never waits).
    pub fn pending<'a>(&mut self, names: &[&'a str]) -> Result<Vec<&'a str>> {
        self.drain()?;
        Ok(names
            .iter()
            .copied()
            .filter(|n| !self.ready.contains(*n))
            .collect())
    }

    /// Sleeps until a node signals (or `timeout` passes), then reads what arrived.
    ///
    /// The timeout only bounds the sleep so that the caller can check on its nodes (a node
    /// that died never signals); the wake-up itself is the signal's event.
    pub fn wait(&mut self, timeout: Duration) -> Result<()> {
        self.listener
            .timed_wait(|_| {}, timeout)
            .map_err(|e| Error::ipc("wait", &self.service, e))?;
        self.drain()
    }
}

impl Bus {
    /// Full name of a control service (`<prefix>/<suffix>`), e.g. [`READY_SERVICE`].
    pub fn control_service_name(&self, suffix: &str) -> String {
        format!("{}/{suffix}", self.config().prefix)
    }

    /// Subscribes to the readiness handshake. Create it before starting the nodes it waits
    /// for: signals sent before it exists are not kept.
    pub fn ready_watch(&self) -> Result<ReadyWatch> {
        let node = self.node("ready-watch")?;
        let service = self.control_service_name(READY_SERVICE);
        let subscriber = node
            .pubsub_service_named::<ReadySignal>(&service, ready_ports(self))?
            .subscriber_builder()
            .buffer_size(self.config().subscriber_buffer)
            .create()
            .map_err(|e| Error::ipc("create subscriber", &service, e))?;
        let listener = node
            .event_service_with(&service, ready_ports(self))?
            .listener_builder()
            .create()
            .map_err(|e| Error::ipc("create listener", &service, e))?;
        Ok(ReadyWatch {
            service,
            subscriber,
            listener,
            ready: BTreeSet::new(),
            _node: node,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_cut_at_a_char_boundary() {
        assert_eq!(ReadySignal::new("learner").name(), Some("learner"));
        let long = "é".repeat(40); // 80 bytes
        let s = ReadySignal::new(&long);
        assert_eq!(s.name().map(str::len), Some(64));
        let bad = ReadySignal {
            name_len: 2,
            name: {
                let mut n = [0u8; READY_NAME_BYTES];
                n[0] = 0xff;
                n
            },
            ..ReadySignal::default()
        };
        assert_eq!(bad.name(), None);
    }
}
