//! iceoryx2 services, ports and event-driven waiting, all under one configurable prefix.
//!
//! Each [`Topic`] is one iceoryx2 publish-subscribe service `<prefix>/<topic>` plus an event
//! service of the same name: a [`Publisher`] sends the sample and then notifies, and an
//! event-mode [`Subscriber`] sleeps on its listener (through a `WaitSet`) until notified. In
//! spin mode subscribers poll instead and own no listener.
//!
//! The prefix is also iceoryx2's file prefix, so everything a bus creates in `/dev/shm` and
//! `/tmp/iceoryx2` is namespaced by it: two buses with different prefixes never see each other's
//! services or nodes, which is how tests on a shared machine stay apart.

use std::cell::{Cell, RefCell};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::{
    CallbackProgression, FileName, FilePath, LogLevel, NodeBuilder, NodeName, SemanticString,
    ServiceName, WaitSetBuilder, ZeroCopySend, ipc,
};

use crate::clock::{Clock, WallClock};
use crate::error::{Error, Result};
use crate::messages::{Message, Topic};
use crate::pacing::{SequenceTracker, SourceStats};

/// How a subscriber waits for data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum WaitMode {
    /// Sleep on iceoryx2 event notifications (a `WaitSet`): no CPU while idle. The default.
    Event,
    /// Busy-poll the subscriber: lowest latency, one core at 100 %.
    Spin,
}

/// Longest a waiting loop sleeps before it looks at its stop flag again.
const STOP_POLL: Duration = Duration::from_millis(20);

/// Settings of a [`Bus`], serialisable so a parent can hand them to a child node process.
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `prefix` | (required) | service-name and shared-memory file prefix | 1–40 of `[A-Za-z0-9_-]` |
/// | `wait_mode` | [`WaitMode::Event`] | how subscribers wait | |
/// | `subscriber_buffer` | 512 | samples a subscriber queues (4.3 s at 120 Hz) before the oldest is overwritten | 1–65536 |
/// | `max_subscribers` | 8 | subscribers per service | 1–256 |
/// | `max_publishers` | 4 | publishers per service | 1–256 |
/// | `max_nodes` | 32 | nodes that may open one service | 1–1024 |
/// | `iceoryx2_config` | none | iceoryx2 TOML to start from (prefix is still ours) | existing file |
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BusConfig {
    /// Prefix of every service name and shared-memory file.
    pub prefix: String,
    /// How subscribers wait by default.
    pub wait_mode: WaitMode,
    /// Subscriber queue length.
    pub subscriber_buffer: usize,
    /// Subscribers per service.
    pub max_subscribers: usize,
    /// Publishers per service.
    pub max_publishers: usize,
    /// Nodes per service.
    pub max_nodes: usize,
    /// Optional iceoryx2 configuration file.
    pub iceoryx2_config: Option<PathBuf>,
}

impl BusConfig {
    /// Defaults from the table, under `prefix`.
    pub fn new(prefix: impl Into<String>) -> Self {
        Self {
            prefix: prefix.into(),
            wait_mode: WaitMode::Event,
            subscriber_buffer: 512,
            max_subscribers: 8,
            max_publishers: 4,
            max_nodes: 32,
            iceoryx2_config: None,
        }
    }

    /// Sets the wait mode.
    #[must_use]
    pub fn wait_mode(mut self, mode: WaitMode) -> Self {
        self.wait_mode = mode;
        self
    }

    /// Sets the subscriber queue length.
    #[must_use]
    pub fn subscriber_buffer(mut self, samples: usize) -> Self {
        self.subscriber_buffer = samples;
        self
    }

    /// A unique prefix for a test or a throwaway run: `stem`, this process id and a counter.
    pub fn unique_prefix(stem: &str) -> String {
        use std::sync::atomic::AtomicU64;
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let stem: String = stem
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .take(16)
            .collect();
        format!("{stem}-{}-{n}", std::process::id())
    }

    fn validate(&self) -> Result<()> {
        let p = &self.prefix;
        if p.is_empty() || p.len() > 40 {
            return Err(Error::InvalidPrefix {
                prefix: p.clone(),
                reason: "must be 1 to 40 characters long",
            });
        }
        if !p
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(Error::InvalidPrefix {
                prefix: p.clone(),
                reason: "only ASCII letters, digits, '_' and '-' are allowed",
            });
        }
        let ranges: [(&'static str, usize, usize, usize); 4] = [
            ("subscriber_buffer", self.subscriber_buffer, 1, 65_536),
            ("max_subscribers", self.max_subscribers, 1, 256),
            ("max_publishers", self.max_publishers, 1, 256),
            ("max_nodes", self.max_nodes, 1, 1024),
        ];
        for (field, value, lo, hi) in ranges {
            if !(lo..=hi).contains(&value) {
                return Err(Error::InvalidConfig {
                    field,
                    value: value.to_string(),
                    reason: "outside the range in the BusConfig table",
                });
            }
        }
        Ok(())
    }
}

/// Liveness of an iceoryx2 node as iceoryx2 sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[non_exhaustive]
pub enum Liveness {
    /// Its process is running.
    Alive,
    /// Its process died without cleaning up.
    Dead,
    /// This process may not inspect it.
    Inaccessible,
    /// Its resources are inconsistent.
    Undefined,
}

/// One node on the bus.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct NodeInfo {
    /// Node name (empty if its details are unreadable).
    pub name: String,
    /// Owning process id, if known.
    pub pid: Option<i32>,
    /// Liveness.
    pub liveness: Liveness,
}

/// What a dead-node cleanup did.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct CleanupReport {
    /// Dead nodes whose stale resources were removed.
    pub removed: Vec<NodeInfo>,
    /// Dead nodes that could not be cleaned, with iceoryx2's reason.
    pub failed: Vec<(NodeInfo, String)>,
    /// Other prefixes whose every node was dead (a run killed with `kill -9`), cleaned and
    /// retired.
    pub retired_prefixes: Vec<String>,
}

impl CleanupReport {
    /// Whether nothing was found.
    pub fn is_empty(&self) -> bool {
        self.removed.is_empty() && self.failed.is_empty() && self.retired_prefixes.is_empty()
    }
}

impl std::fmt::Display for CleanupReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if !self.removed.is_empty() || self.retired_prefixes.is_empty() {
            write!(
                f,
                "removed stale resources of {} dead node(s)",
                self.removed.len()
            )?;
        }
        for n in &self.removed {
            write!(f, " [{} pid {:?}]", n.name, n.pid)?;
        }
        for (n, why) in &self.failed {
            write!(f, "; could not clean {} pid {:?}: {why}", n.name, n.pid)?;
        }
        if !self.retired_prefixes.is_empty() {
            write!(
                f,
                "{}cleaned the shared memory of dead runs {:?}",
                if self.removed.is_empty() { "" } else { "; " },
                self.retired_prefixes
            )?;
        }
        Ok(())
    }
}

/// A set of services under one prefix: the factory of nodes.
///
/// Creating a bus removes the stale shared memory of nodes that died under the same prefix,
/// and of every other prefix whose nodes are all dead — a run killed with `kill -9` under its
/// own unique prefix leaves ~70 files in `/dev/shm` that no later run would otherwise see
/// (see [`Bus::startup_cleanup`]), so a crash never needs manual cleanup.
///
/// The iceoryx2 configuration is built in code from [`BusConfig`] (or from the file it names),
/// never looked up on disk, so iceoryx2's "no config file" warning does not appear.
#[derive(Debug, Clone)]
pub struct Bus {
    config: BusConfig,
    iox: Config,
    startup_cleanup: CleanupReport,
}

/// A shared flag that asks a node to stop.
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// A flag not yet raised.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every holder to stop.
    pub fn request(&self) {
        self.0.store(true, Ordering::Release);
    }

    /// Whether a stop was requested.
    pub fn is_requested(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }
}

impl Bus {
    /// Validates `config`, builds the iceoryx2 configuration and cleans dead nodes.
    pub fn new(config: BusConfig) -> Result<Self> {
        config.validate()?;
        static LOG_LEVEL: Once = Once::new();
        // iceoryx2 logs to the console; warnings are what matter (IOX2_LOG_LEVEL overrides).
        LOG_LEVEL.call_once(|| iceoryx2::prelude::set_log_level_from_env_or(LogLevel::Warn));
        let mut iox = match &config.iceoryx2_config {
            None => Config::default(),
            Some(path) => {
                let text = path.to_string_lossy();
                let file = FilePath::new(text.as_bytes()).map_err(|e| Error::IpcConfig {
                    path: path.clone(),
                    detail: format!("{e:?}"),
                })?;
                Config::from_file(&file).map_err(|e| Error::IpcConfig {
                    path: path.clone(),
                    detail: format!("{e:?}"),
                })?
            }
        };
        let file_prefix = format!("{}_", config.prefix);
        iox.global.prefix = FileName::new(file_prefix.as_bytes())
            .map_err(|e| Error::ipc("set file prefix", &file_prefix, e))?;
        iox.global.node.cleanup_dead_nodes_on_creation = true;
        iox.global.service.cleanup_dead_nodes_on_open = true;
        let mut bus = Self {
            config,
            iox,
            startup_cleanup: CleanupReport::default(),
        };
        bus.startup_cleanup = bus.cleanup_dead_nodes()?;
        bus.startup_cleanup.retired_prefixes = bus.retire_dead_prefixes();
        Ok(bus)
    }

    /// The prefixes that have node files in this iceoryx2 root (`<prefix>_<id>.node_monitor`).
    fn prefixes_on_disk(&self) -> Vec<String> {
        let dir = std::path::PathBuf::from(self.iox.global.node_dir().to_string());
        let suffix = ".node_monitor";
        let mut out: Vec<String> = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                let stem = name.strip_suffix(suffix)?;
                let (prefix, id) = stem.rsplit_once('_')?;
                id.bytes()
                    .all(|b| b.is_ascii_digit())
                    .then(|| prefix.to_string())
            })
            .collect();
        out.sort();
        out.dedup();
        out
    }

    /// iceoryx2's dead-node cleanup for every other prefix on disk, and the prefix's last file
    /// removed when no node of it is left. Only dead nodes are touched (iceoryx2 checks each
    /// node's owner process), so a live run of another prefix is left alone. Best effort: a
    /// prefix that cannot be inspected is skipped.
    fn retire_dead_prefixes(&self) -> Vec<String> {
        let mut retired = Vec::new();
        for prefix in self.prefixes_on_disk() {
            if prefix == self.config.prefix {
                continue;
            }
            let mut other = self.config.clone();
            other.prefix = prefix.clone();
            if other.validate().is_err() {
                continue;
            }
            let mut iox = self.iox.clone();
            let Ok(file_prefix) = FileName::new(format!("{prefix}_").as_bytes()) else {
                continue;
            };
            iox.global.prefix = file_prefix;
            let bus = Self {
                config: other,
                iox,
                startup_cleanup: CleanupReport::default(),
            };
            let Ok(nodes) = bus.nodes() else { continue };
            // Only a prefix whose every node is dead: inaccessible or undefined ones (another
            // user's, one being created) are not ours to touch.
            if nodes.is_empty() || nodes.iter().any(|n| n.liveness != Liveness::Dead) {
                continue;
            }
            if bus.cleanup_dead_nodes().is_ok_and(|r| r.failed.is_empty())
                && bus.retire().unwrap_or(false)
            {
                retired.push(prefix);
            }
        }
        retired
    }

    /// The settings.
    pub fn config(&self) -> &BusConfig {
        &self.config
    }

    /// The iceoryx2 configuration every node of this bus uses.
    pub fn iceoryx2_config(&self) -> &Config {
        &self.iox
    }

    /// Dead nodes found and cleaned when the bus was created.
    pub fn startup_cleanup(&self) -> &CleanupReport {
        &self.startup_cleanup
    }

    /// Full service name of `topic`.
    pub fn service_name(&self, topic: Topic) -> String {
        format!("{}/{}", self.config.prefix, topic.name())
    }

    /// Every node under this prefix and whether it is alive.
    pub fn nodes(&self) -> Result<Vec<NodeInfo>> {
        let mut out = Vec::new();
        iceoryx2::node::Node::<ipc::Service>::list(&self.iox, |state| {
            out.push(node_info(&state));
            CallbackProgression::Continue
        })
        .map_err(|e| Error::ipc("list nodes", &self.config.prefix, e))?;
        Ok(out)
    }

    /// Removes the stale resources of every dead node under this prefix.
    pub fn cleanup_dead_nodes(&self) -> Result<CleanupReport> {
        let mut report = CleanupReport::default();
        iceoryx2::node::Node::<ipc::Service>::list(&self.iox, |state| {
            if let NodeState::Dead(view) = state {
                let info = node_info(&NodeState::Dead(view.clone()));
                match view.try_remove_stale_resources() {
                    Ok(()) => report.removed.push(info),
                    // Someone else (a node being created) cleaned it first: it is gone.
                    Err(iceoryx2::node::NodeCleanupFailure::ResourcesAlreadyCleanedUp) => {
                        report.removed.push(info)
                    }
                    Err(e) => report.failed.push((info, format!("{e:?}"))),
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|e| Error::ipc("list nodes", &self.config.prefix, e))?;
        Ok(report)
    }

    /// Removes the one file iceoryx2 keeps per prefix after its last node is gone (a 16-byte
    /// node counter in `/dev/shm`), for throwaway prefixes such as tests and benchmarks.
    /// Returns `false` and removes nothing while any node of this prefix still exists.
    pub fn retire(&self) -> Result<bool> {
        if !self.nodes()?.is_empty() {
            return Ok(false);
        }
        // SAFETY: iceoryx2 requires that no process uses the domain any more; no node of this
        // prefix exists (checked just above), and retire is meant for prefixes unique to one
        // test or run, so none can appear concurrently.
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&self.iox) }
            .map_err(|e| Error::ipc("remove domain segment", &self.config.prefix, e))
    }

    /// Opens a node named `name` in the calling thread, with a wall clock and its own stop
    /// flag. Its ports must stay in this thread.
    pub fn node(&self, name: &str) -> Result<NodeContext> {
        self.node_with(name, Arc::new(WallClock::new()), StopFlag::new())
    }

    /// Opens a node with an injected clock and stop flag.
    pub fn node_with(
        &self,
        name: &str,
        clock: Arc<dyn Clock>,
        stop: StopFlag,
    ) -> Result<NodeContext> {
        let node_name = NodeName::new(name).map_err(|e| Error::ipc("name node", name, e))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&self.iox)
            .create::<ipc::Service>()
            .map_err(|e| Error::ipc("create node", name, e))?;
        Ok(NodeContext {
            name: name.to_string(),
            bus: self.clone(),
            node,
            clock,
            stop,
        })
    }
}

fn node_info(state: &NodeState<ipc::Service>) -> NodeInfo {
    let (details, liveness) = match state {
        NodeState::Alive(v) => (v.details().clone(), Liveness::Alive),
        NodeState::Dead(v) => (v.details().clone(), Liveness::Dead),
        NodeState::Inaccessible(_) => (None, Liveness::Inaccessible),
        NodeState::Undefined(_) => (None, Liveness::Undefined),
    };
    NodeInfo {
        name: details
            .as_ref()
            .map(|d| d.name().as_str().to_string())
            .unwrap_or_default(),
        pid: details.as_ref().map(|d| d.process_id().value()),
        liveness,
    }
}

/// Why a [`NodeContext::wait_loop`] callback runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Wake {
    /// At least one input has (or was notified of) new samples.
    Data,
    /// The idle interval passed with no data.
    Idle,
}

/// Something a node can wait on: a [`Subscriber`] of any payload.
pub trait Input {
    /// The event listener, in event mode.
    fn listener(&self) -> Option<&Listener<ipc::Service>>;
    /// Whether samples are queued.
    fn has_data(&self) -> Result<bool>;
}

/// A node: one iceoryx2 node plus its clock and stop flag, living in one thread.
pub struct NodeContext {
    name: String,
    bus: Bus,
    node: iceoryx2::node::Node<ipc::Service>,
    clock: Arc<dyn Clock>,
    stop: StopFlag,
}

impl std::fmt::Debug for NodeContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeContext")
            .field("name", &self.name)
            .field("prefix", &self.bus.config.prefix)
            .finish_non_exhaustive()
    }
}

impl NodeContext {
    /// The node's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The bus it belongs to.
    pub fn bus(&self) -> &Bus {
        &self.bus
    }

    /// The injected clock.
    pub fn clock(&self) -> &Arc<dyn Clock> {
        &self.clock
    }

    /// The stop flag.
    pub fn stop_flag(&self) -> &StopFlag {
        &self.stop
    }

    /// Whether the node was asked to stop.
    pub fn stop_requested(&self) -> bool {
        self.stop.is_requested()
    }

    fn pubsub_service<M: Message>(
        &self,
    ) -> Result<(
        String,
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()>,
    )> {
        let name = self.bus.service_name(M::TOPIC);
        let service = self.pubsub_service_named::<M>(&name, self.bus.config.max_publishers)?;
        Ok((name, service))
    }

    /// Opens (or creates) the publish-subscribe service `name` with the bus's limits, but
    /// `max_publishers` publishers.
    pub(crate) fn pubsub_service_named<M: ZeroCopySend + core::fmt::Debug + 'static>(
        &self,
        name: &str,
        max_publishers: usize,
    ) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()>>
    {
        let service_name =
            ServiceName::new(name).map_err(|e| Error::ipc("name service", name, e))?;
        let c = &self.bus.config;
        self.node
            .service_builder(&service_name)
            .publish_subscribe::<M>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(c.subscriber_buffer)
            .subscriber_max_borrowed_samples(2)
            .history_size(0)
            .max_subscribers(c.max_subscribers)
            .max_publishers(max_publishers)
            .max_nodes(c.max_nodes)
            .open_or_create()
            .map_err(|e| Error::ipc("open publish-subscribe service", name, e))
    }

    fn event_service(
        &self,
        name: &str,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>> {
        self.event_service_with(name, self.bus.config.max_publishers)
    }

    /// Opens (or creates) the event service `name` with `max_notifiers` notifiers.
    pub(crate) fn event_service_with(
        &self,
        name: &str,
        max_notifiers: usize,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>> {
        let service_name =
            ServiceName::new(name).map_err(|e| Error::ipc("name service", name, e))?;
        let c = &self.bus.config;
        self.node
            .service_builder(&service_name)
            .event()
            .max_listeners(c.max_subscribers)
            .max_notifiers(max_notifiers)
            .max_nodes(c.max_nodes)
            .open_or_create()
            .map_err(|e| Error::ipc("open event service", name, e))
    }

    /// A publisher of `M` on its topic's service (created if absent).
    pub fn publisher<M: Message + Copy>(&self) -> Result<Publisher<M>> {
        let (name, service) = self.pubsub_service::<M>()?;
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| Error::ipc("create publisher", &name, e))?;
        let notifier = self
            .event_service(&name)?
            .notifier_builder()
            .create()
            .map_err(|e| Error::ipc("create notifier", &name, e))?;
        Ok(Publisher {
            service: name,
            publisher,
            notifier,
            sent: Cell::new(0),
        })
    }

    /// A subscriber of `M` in the bus's wait mode, queueing `subscriber_buffer` samples.
    pub fn subscriber<M: Message + Copy>(&self) -> Result<Subscriber<M>> {
        self.subscriber_with(self.bus.config.wait_mode, self.bus.config.subscriber_buffer)
    }

    /// A subscriber of `M` with an explicit wait mode and queue length
    /// (at most the bus's `subscriber_buffer`).
    pub fn subscriber_with<M: Message + Copy>(
        &self,
        mode: WaitMode,
        buffer: usize,
    ) -> Result<Subscriber<M>> {
        if buffer == 0 || buffer > self.bus.config.subscriber_buffer {
            return Err(Error::InvalidConfig {
                field: "buffer",
                value: buffer.to_string(),
                reason: "a subscriber queue must be 1 ..= the bus's subscriber_buffer",
            });
        }
        let (name, service) = self.pubsub_service::<M>()?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| Error::ipc("create subscriber", &name, e))?;
        let listener = match mode {
            WaitMode::Spin => None,
            WaitMode::Event => Some(
                self.event_service(&name)?
                    .listener_builder()
                    .create()
                    .map_err(|e| Error::ipc("create listener", &name, e))?,
            ),
        };
        Ok(Subscriber {
            service: name,
            subscriber,
            listener,
            tracker: RefCell::new(SequenceTracker::default()),
        })
    }

    /// Runs `on_wake` whenever one of `inputs` has data, and with [`Wake::Idle`] after `idle`
    /// without data, until the node is asked to stop or `on_wake` breaks.
    ///
    /// Event mode (any input with a listener) sleeps in an iceoryx2 `WaitSet`; otherwise it
    /// busy-polls. Notifications are consumed before `on_wake` runs, so a sample that arrives
    /// while it runs wakes the loop again: nothing is missed. `on_wake` should drain the
    /// inputs it cares about.
    pub fn wait_loop(
        &self,
        inputs: &[&dyn Input],
        idle: Duration,
        mut on_wake: impl FnMut(Wake) -> Result<ControlFlow<()>>,
    ) -> Result<()> {
        let listeners: Vec<&Listener<ipc::Service>> =
            inputs.iter().filter_map(|i| i.listener()).collect();
        if listeners.is_empty() {
            return self.spin_loop(inputs, idle, on_wake);
        }
        let waitset = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .map_err(|e| Error::ipc("create waitset", &self.name, e))?;
        let mut guards = Vec::with_capacity(listeners.len());
        for l in &listeners {
            guards.push(
                waitset
                    .attach_notification(*l)
                    .map_err(|e| Error::ipc("attach listener", &self.name, e))?,
            );
        }
        let slice = idle.min(STOP_POLL);
        let idle_ns = u64::try_from(idle.as_nanos()).unwrap_or(u64::MAX);
        let mut last = self.clock.now_ns();
        loop {
            if self.stop_requested() {
                return Ok(());
            }
            let mut notified = false;
            let run = waitset
                .wait_and_process_once_with_timeout(
                    |_| {
                        notified = true;
                        CallbackProgression::Continue
                    },
                    slice,
                )
                .map_err(|e| Error::ipc("wait", &self.name, e))?;
            if matches!(
                run,
                iceoryx2::waitset::WaitSetRunResult::TerminationRequest
                    | iceoryx2::waitset::WaitSetRunResult::Interrupt
            ) {
                self.stop.request();
                return Ok(());
            }
            if notified {
                for l in &listeners {
                    l.try_wait(|_| {})
                        .map_err(|e| Error::ipc("consume notifications", &self.name, e))?;
                }
            }
            // A publisher in spin mode may not reach every listener in time; samples are the
            // truth, notifications only the doorbell.
            let mut data = notified;
            if !data {
                for i in inputs {
                    data |= i.has_data()?;
                }
            }
            let now = self.clock.now_ns();
            let wake = if data {
                Wake::Data
            } else if now.saturating_sub(last) >= idle_ns {
                Wake::Idle
            } else {
                continue;
            };
            last = now;
            if on_wake(wake)?.is_break() {
                return Ok(());
            }
        }
    }

    fn spin_loop(
        &self,
        inputs: &[&dyn Input],
        idle: Duration,
        mut on_wake: impl FnMut(Wake) -> Result<ControlFlow<()>>,
    ) -> Result<()> {
        let idle_ns = u64::try_from(idle.as_nanos()).unwrap_or(u64::MAX);
        let mut last = self.clock.now_ns();
        loop {
            if self.stop_requested() {
                return Ok(());
            }
            let mut data = false;
            for i in inputs {
                data |= i.has_data()?;
            }
            let wake = if data {
                Some(Wake::Data)
            } else {
                let now = self.clock.now_ns();
                (now.saturating_sub(last) >= idle_ns).then_some(Wake::Idle)
            };
            match wake {
                Some(w) => {
                    last = self.clock.now_ns();
                    if on_wake(w)?.is_break() {
                        return Ok(());
                    }
                }
                None => std::hint::spin_loop(),
            }
        }
    }
}

/// Sends payloads of one topic; after each sample it rings the topic's event service so that
/// event-mode subscribers wake.
pub struct Publisher<M: Message + Copy> {
    service: String,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, M, ()>,
    notifier: Notifier<ipc::Service>,
    sent: Cell<u64>,
}

impl<M: Message + Copy> std::fmt::Debug for Publisher<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Publisher")
            .field("service", &self.service)
            .field("sent", &self.sent.get())
            .finish_non_exhaustive()
    }
}

impl<M: Message + Copy> Publisher<M> {
    /// Copies `msg` into shared memory, delivers it to every subscriber and notifies them.
    /// Returns how many subscribers received it. Never blocks: a full subscriber queue loses
    /// its oldest sample (which that subscriber then counts as a sequence gap).
    pub fn send(&self, msg: &M) -> Result<usize> {
        let delivered = self
            .publisher
            .send_copy(*msg)
            .map_err(|e| Error::ipc("send", &self.service, e))?;
        self.notifier
            .notify()
            .map_err(|e| Error::ipc("notify", &self.service, e))?;
        self.sent.set(self.sent.get() + 1);
        Ok(delivered)
    }

    /// Messages sent so far.
    pub fn sent(&self) -> u64 {
        self.sent.get()
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// Receives payloads of one topic and counts every source's sequence gaps.
pub struct Subscriber<M: Message + Copy> {
    service: String,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, M, ()>,
    listener: Option<Listener<ipc::Service>>,
    tracker: RefCell<SequenceTracker>,
}

impl<M: Message + Copy> std::fmt::Debug for Subscriber<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Subscriber")
            .field("service", &self.service)
            .field("event_mode", &self.listener.is_some())
            .finish_non_exhaustive()
    }
}

impl<M: Message + Copy> Subscriber<M> {
    /// The next queued payload, copied out of shared memory, or `None` if the queue is empty.
    pub fn receive(&self) -> Result<Option<M>> {
        let sample = self
            .subscriber
            .receive()
            .map_err(|e| Error::ipc("receive", &self.service, e))?;
        Ok(sample.map(|s| {
            let msg: M = *s;
            let h = msg.header();
            self.tracker.borrow_mut().observe(h.source_id, h.sequence);
            msg
        }))
    }

    /// Receives every queued payload into `f`; returns how many.
    pub fn drain(&self, mut f: impl FnMut(M)) -> Result<usize> {
        let mut n = 0;
        while let Some(m) = self.receive()? {
            f(m);
            n += 1;
        }
        Ok(n)
    }

    /// Sequence counters per source (gaps mean lost samples).
    pub fn sequence_stats(&self) -> std::collections::BTreeMap<u32, SourceStats> {
        self.tracker.borrow().sources().clone()
    }

    /// Sequence counters summed over sources.
    pub fn total_stats(&self) -> SourceStats {
        self.tracker.borrow().total()
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

impl<M: Message + Copy> Input for Subscriber<M> {
    fn listener(&self) -> Option<&Listener<ipc::Service>> {
        self.listener.as_ref()
    }

    fn has_data(&self) -> Result<bool> {
        self.subscriber
            .has_samples()
            .map_err(|e| Error::ipc("poll", &self.service, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_are_validated() {
        for bad in ["", "a/b", "with space", &"x".repeat(41)] {
            assert!(matches!(
                BusConfig::new(bad).validate(),
                Err(Error::InvalidPrefix { .. })
            ));
        }
        assert!(BusConfig::new("ok_prefix-1").validate().is_ok());
        assert!(matches!(
            BusConfig::new("p").subscriber_buffer(0).validate(),
            Err(Error::InvalidConfig {
                field: "subscriber_buffer",
                ..
            })
        ));
    }

    #[test]
    fn unique_prefixes_differ_and_are_valid() {
        let a = BusConfig::unique_prefix("a test/name");
        let b = BusConfig::unique_prefix("a test/name");
        assert_ne!(a, b);
        assert!(BusConfig::new(a).validate().is_ok());
    }
}
