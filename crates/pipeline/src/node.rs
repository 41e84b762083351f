//! Nodes: the same body runs as a thread of this process or as a separate process.
//!
//! A node body is a function of a [`NodeContext`]. [`NodeRegistry`] names bodies so that a child
//! process can find its own by name; [`Supervisor`] starts them as threads (the default) or
//! processes and watches them. A child process learns its node name and bus settings from
//! environment variables and stops when its standard input closes, so it never outlives its
//! parent. iceoryx2 ports are not `Send`: every port is created inside the thread that uses it,
//! which is why a body receives the context rather than ready-made ports.

use std::collections::BTreeMap;
use std::io::Read;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use crate::clock::{Clock, WallClock};
use crate::error::{Error, Result};
use crate::transport::{Bus, BusConfig, NodeContext, StopFlag};

/// Environment variable naming the node a child process runs.
pub const ENV_NODE: &str = "HOAPIMIT_NODE";
/// Environment variable holding the child's [`BusConfig`] as JSON.
pub const ENV_BUS: &str = "HOAPIMIT_BUS";

/// A node body.
pub type NodeBody = Arc<dyn Fn(&NodeContext) -> Result<()> + Send + Sync>;

/// Node bodies by name.
#[derive(Clone, Default)]
pub struct NodeRegistry {
    bodies: BTreeMap<String, NodeBody>,
}

impl std::fmt::Debug for NodeRegistry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_set().entries(self.bodies.keys()).finish()
    }
}

impl NodeRegistry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers `body` under `name` (replacing an earlier one).
    #[must_use]
    pub fn with(
        mut self,
        name: &str,
        body: impl Fn(&NodeContext) -> Result<()> + Send + Sync + 'static,
    ) -> Self {
        self.bodies.insert(name.to_string(), Arc::new(body));
        self
    }

    /// The body registered as `name`.
    pub fn get(&self, name: &str) -> Result<NodeBody> {
        self.bodies
            .get(name)
            .cloned()
            .ok_or_else(|| Error::UnknownNode {
                name: name.to_string(),
                known: self.names().join(", "),
            })
    }

    /// Registered names.
    pub fn names(&self) -> Vec<String> {
        self.bodies.keys().cloned().collect()
    }
}

/// The state of a started node.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum NodeStatus {
    /// Still running.
    Running,
    /// Finished successfully.
    Finished,
    /// Its body returned an error or panicked (threads), or it exited non-zero (processes).
    Failed(String),
    /// Its process was killed by a signal.
    Killed(String),
}

/// A node started by a [`Supervisor`].
#[derive(Debug)]
pub struct NodeHandle<T = ()> {
    name: String,
    stop: StopFlag,
    kind: HandleKind<T>,
}

#[derive(Debug)]
enum HandleKind<T> {
    Thread(
        Option<JoinHandle<Result<T>>>,
        Option<std::result::Result<T, String>>,
    ),
    Process(Child, Option<std::process::ExitStatus>),
}

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".to_string())
}

fn describe_exit(status: std::process::ExitStatus) -> NodeStatus {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(sig) = status.signal() {
            let name = match sig {
                9 => " (SIGKILL)",
                15 => " (SIGTERM)",
                6 => " (SIGABRT)",
                11 => " (SIGSEGV)",
                _ => "",
            };
            return NodeStatus::Killed(format!("signal {sig}{name}"));
        }
    }
    if status.success() {
        NodeStatus::Finished
    } else {
        NodeStatus::Failed(status.to_string())
    }
}

impl<T> NodeHandle<T> {
    /// The node's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The child's process id (processes only).
    pub fn pid(&self) -> Option<u32> {
        match &self.kind {
            HandleKind::Process(c, _) => Some(c.id()),
            HandleKind::Thread(..) => None,
        }
    }

    /// Polls the node without blocking.
    pub fn status(&mut self) -> Result<NodeStatus> {
        match &mut self.kind {
            HandleKind::Thread(join, done) => {
                if done.is_none()
                    && join.as_ref().is_some_and(|j| j.is_finished())
                    && let Some(j) = join.take()
                {
                    *done = Some(match j.join() {
                        Ok(Ok(v)) => Ok(v),
                        Ok(Err(e)) => Err(crate::error::chain(&e)),
                        Err(p) => Err(panic_text(p)),
                    });
                }
                Ok(match done {
                    None => NodeStatus::Running,
                    Some(Ok(_)) => NodeStatus::Finished,
                    Some(Err(e)) => NodeStatus::Failed(e.clone()),
                })
            }
            HandleKind::Process(child, exit) => {
                if exit.is_none() {
                    *exit = child.try_wait().map_err(|source| Error::Process {
                        node: self.name.clone(),
                        action: "wait",
                        source,
                    })?;
                }
                Ok(exit.map_or(NodeStatus::Running, describe_exit))
            }
        }
    }

    /// Kills a process node at once with SIGKILL, leaving its shared memory stale on purpose
    /// (this is what a crash looks like). Threads cannot be killed: they are asked to stop.
    pub fn kill(&mut self) -> Result<()> {
        match &mut self.kind {
            HandleKind::Process(child, exit) => {
                if exit.is_none() {
                    child.kill().map_err(|source| Error::Process {
                        node: self.name.clone(),
                        action: "kill",
                        source,
                    })?;
                    *exit = Some(child.wait().map_err(|source| Error::Process {
                        node: self.name.clone(),
                        action: "wait",
                        source,
                    })?);
                }
                Ok(())
            }
            HandleKind::Thread(..) => {
                self.stop.request();
                Ok(())
            }
        }
    }

    /// Asks the node to stop and waits up to `timeout` for it; returns a thread body's value.
    /// A process that does not stop in time is killed, a thread is left detached; both are
    /// reported as [`Error::Timeout`]. A process that exited non-zero or by a signal is
    /// [`Error::NodeDied`], a thread body's error [`Error::NodeFailed`].
    pub fn stop(mut self, timeout: Duration) -> Result<Option<T>> {
        self.stop.request();
        let name = self.name.clone();
        match &mut self.kind {
            HandleKind::Thread(join, done) => {
                let clock = WallClock::new();
                let deadline =
                    clock.now_ns() + u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
                while join.as_ref().is_some_and(|j| !j.is_finished()) {
                    if clock.now_ns() >= deadline {
                        // The thread is left running detached: threads cannot be killed.
                        return Err(Error::Timeout {
                            what: format!("node thread {name:?} to stop"),
                            waited: timeout,
                        });
                    }
                    std::thread::sleep(Duration::from_millis(2));
                }
                if let Some(j) = join.take() {
                    *done = Some(match j.join() {
                        Ok(Ok(v)) => Ok(v),
                        Ok(Err(e)) => Err(crate::error::chain(&e)),
                        Err(p) => Err(panic_text(p)),
                    });
                }
                match done.take() {
                    Some(Ok(v)) => Ok(Some(v)),
                    Some(Err(detail)) => Err(Error::NodeFailed { node: name, detail }),
                    None => Ok(None),
                }
            }
            HandleKind::Process(child, exit) => {
                // Closing stdin is the stop request a child node listens for.
                drop(child.stdin.take());
                let clock = WallClock::new();
                let deadline =
                    clock.now_ns() + u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
                while exit.is_none() {
                    *exit = child.try_wait().map_err(|source| Error::Process {
                        node: name.clone(),
                        action: "wait",
                        source,
                    })?;
                    if exit.is_some() {
                        break;
                    }
                    if clock.now_ns() >= deadline {
                        child.kill().ok();
                        child.wait().ok();
                        return Err(Error::Timeout {
                            what: format!("node process {name:?} to stop"),
                            waited: timeout,
                        });
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
                match exit.map(describe_exit) {
                    Some(NodeStatus::Finished) | None => Ok(None),
                    Some(NodeStatus::Failed(status) | NodeStatus::Killed(status)) => {
                        Err(Error::NodeDied { node: name, status })
                    }
                    Some(NodeStatus::Running) => Ok(None),
                }
            }
        }
    }
}

/// Starts nodes on one bus and tells when they die.
#[derive(Clone)]
pub struct Supervisor {
    bus: Bus,
    clock: Arc<dyn Clock>,
}

impl std::fmt::Debug for Supervisor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Supervisor")
            .field("prefix", &self.bus.config().prefix)
            .finish_non_exhaustive()
    }
}

impl Supervisor {
    /// A supervisor for `bus` whose thread nodes use the wall clock.
    pub fn new(bus: Bus) -> Self {
        Self {
            bus,
            clock: Arc::new(WallClock::new()),
        }
    }

    /// A supervisor whose thread nodes share `clock` (e.g. a [`crate::ManualClock`]).
    pub fn with_clock(bus: Bus, clock: Arc<dyn Clock>) -> Self {
        Self { bus, clock }
    }

    /// The bus.
    pub fn bus(&self) -> &Bus {
        &self.bus
    }

    /// Runs `body` as a thread named `name`; its ports are created inside that thread.
    pub fn spawn_thread<T: Send + 'static>(
        &self,
        name: &str,
        body: impl FnOnce(&NodeContext) -> Result<T> + Send + 'static,
    ) -> Result<NodeHandle<T>> {
        let stop = StopFlag::new();
        let bus = self.bus.clone();
        let clock = self.clock.clone();
        let node_name = name.to_string();
        let thread_stop = stop.clone();
        let join = std::thread::Builder::new()
            .name(name.chars().take(15).collect())
            .spawn(move || {
                let ctx = bus.node_with(&node_name, clock, thread_stop)?;
                body(&ctx)
            })
            .map_err(|source| Error::Process {
                node: name.to_string(),
                action: "spawn",
                source,
            })?;
        Ok(NodeHandle {
            name: name.to_string(),
            stop,
            kind: HandleKind::Thread(Some(join), None),
        })
    }

    /// Runs the registered node `name` as a thread.
    pub fn spawn_registered(&self, registry: &NodeRegistry, name: &str) -> Result<NodeHandle> {
        let body = registry.get(name)?;
        self.spawn_thread(name, move |ctx| body(ctx))
    }

    /// Runs node `name` as a child process: `command` must reach [`child_main`] (e.g.
    /// `hoapimit node NAME`, or a test binary selecting its child role). The child gets the
    /// node name and bus settings in [`ENV_NODE`] / [`ENV_BUS`] and a piped stdin whose closing
    /// means "stop".
    pub fn spawn_process(&self, name: &str, mut command: Command) -> Result<NodeHandle> {
        let bus_json = serde_json::to_string(self.bus.config()).map_err(|source| Error::Json {
            context: "bus config for a child node",
            source,
        })?;
        let child = command
            .env(ENV_NODE, name)
            .env(ENV_BUS, bus_json)
            .stdin(Stdio::piped())
            .spawn()
            .map_err(|source| Error::Process {
                node: name.to_string(),
                action: "spawn",
                source,
            })?;
        Ok(NodeHandle {
            name: name.to_string(),
            stop: StopFlag::new(),
            kind: HandleKind::Process(child, None),
        })
    }

    /// Waits until iceoryx2 sees a node named `name` in state `alive` (or not alive), polling
    /// for at most `timeout`.
    pub fn wait_for_node(&self, name: &str, alive: bool, timeout: Duration) -> Result<()> {
        let clock = WallClock::new();
        let deadline = clock.now_ns() + u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
        loop {
            let present = self
                .bus
                .nodes()?
                .into_iter()
                .any(|n| n.name == name && n.liveness == crate::transport::Liveness::Alive);
            if present == alive {
                return Ok(());
            }
            if clock.now_ns() >= deadline {
                return Err(Error::Timeout {
                    what: format!(
                        "node {name:?} to become {}",
                        if alive { "alive" } else { "not alive" }
                    ),
                    waited: timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// The entry point of a child node process.
///
/// Returns `None` when this process is not a child node (no [`ENV_NODE`]); otherwise runs the
/// registered node on the bus described by [`ENV_BUS`] with a wall clock until it finishes or
/// its stdin closes, and returns its result.
pub fn child_main(registry: &NodeRegistry) -> Option<Result<()>> {
    let name = std::env::var(ENV_NODE).ok()?;
    Some(run_child(registry, &name))
}

/// Closes every file descriptor above stderr that this process inherited.
///
/// iceoryx2 marks a node alive by a lock on a file; a child that inherited its parent's
/// descriptor of such a file would keep the parent's nodes "alive" after the parent died.
/// Runs first thing in a child, before any thread or iceoryx2 resource exists.
#[cfg(target_os = "linux")]
fn close_inherited_fds() {
    use std::os::fd::{FromRawFd, OwnedFd};
    let fds: Vec<i32> = match std::fs::read_dir("/proc/self/fd") {
        Ok(dir) => dir
            .filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
            .filter(|fd| *fd > 2)
            .collect(),
        Err(_) => return,
    };
    for fd in fds {
        // The directory handle used for the listing is already closed: skip what is gone.
        if std::fs::symlink_metadata(format!("/proc/self/fd/{fd}")).is_ok() {
            // SAFETY: single-threaded at this point and nothing in this process owns `fd`
            // (it was inherited across exec); closing it once is sound.
            drop(unsafe { OwnedFd::from_raw_fd(fd) });
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn close_inherited_fds() {}

fn run_child(registry: &NodeRegistry, name: &str) -> Result<()> {
    close_inherited_fds();
    let body = registry.get(name)?;
    let json = std::env::var(ENV_BUS).map_err(|e| Error::ChildEnv {
        variable: ENV_BUS,
        detail: e.to_string(),
    })?;
    let config: BusConfig = serde_json::from_str(&json).map_err(|e| Error::ChildEnv {
        variable: ENV_BUS,
        detail: e.to_string(),
    })?;
    let bus = Bus::new(config)?;
    let stop = StopFlag::new();
    let watcher_stop = stop.clone();
    // Stdin closing (the parent's stop request, or the parent's death) raises the stop flag.
    std::thread::Builder::new()
        .name("stdin-watch".into())
        .spawn(move || {
            let mut sink = [0u8; 64];
            let mut stdin = std::io::stdin();
            while matches!(stdin.read(&mut sink), Ok(n) if n > 0) {}
            watcher_stop.request();
        })
        .map_err(|source| Error::Process {
            node: name.to_string(),
            action: "spawn",
            source,
        })?;
    let ctx = bus.node_with(name, Arc::new(WallClock::new()), stop)?;
    body(&ctx)
}
