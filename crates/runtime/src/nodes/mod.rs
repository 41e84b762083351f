//! The real pipeline nodes of Fig. 1 — mocap source, retarget, learner, robot, recorder — as
//! bodies that run as threads of one process or as processes of their own, and the registry
//! that names them.

mod learner;
mod recorder;
mod retarget;
mod robot;
mod source;

use std::sync::Arc;

use anyhow::{Context, Result};
use pipeline::{NodeContext, NodeRegistry, ReadyPort};

use crate::run::RunConfig;
use crate::shared::Shared;

pub use learner::{
    ForwardModelSource, IterationRow, LearnerReport, ScoreRow, SegmentRow, StopReason,
};
pub use source::{KEY_HELP, Key, KeyLog, mimic_ticks};

/// A node of the pipeline. The name is the node's on the bus, in logs and on the command
/// line (`hoapimit node NAME`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NodeName {
    /// Writes every channel into the MCAP log.
    Recorder,
    /// The simulated HOAP-2 (or its driver).
    Robot,
    /// Mocap frames → the robot's 9 DOF.
    Retarget,
    /// The paper's databases, mode logic and playback.
    Learner,
    /// The teacher's frames and keys.
    Source,
}

impl NodeName {
    /// Every node in start order: the source last, once the others are subscribed.
    pub const START_ORDER: [NodeName; 5] = [
        NodeName::Recorder,
        NodeName::Robot,
        NodeName::Retarget,
        NodeName::Learner,
        NodeName::Source,
    ];

    /// The node's name on the bus.
    #[must_use]
    pub const fn as_str(self) -> &'static str {
        match self {
            NodeName::Recorder => "recorder",
            NodeName::Robot => "robot",
            NodeName::Retarget => "retarget",
            NodeName::Learner => "learner",
            NodeName::Source => "source",
        }
    }

    /// The node called `name`, `None` for any other name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<NodeName> {
        NodeName::START_ORDER
            .into_iter()
            .find(|n| n.as_str() == name)
    }
}

impl std::fmt::Display for NodeName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a node body is handed besides its context: the run, the run's shared state, and its
/// end of the readiness handshake ([`pipeline::ReadyPort`]).
pub(crate) struct Env {
    pub(crate) run: RunConfig,
    pub(crate) shared: Arc<Shared>,
    ready: ReadyPort,
}

impl Env {
    /// Tells the supervisor that node `name` has created every port it reads from, so the
    /// source may start: a real handshake over iceoryx2 (`<prefix>/ready`), which the
    /// supervisor waits on before it starts the source.
    pub(crate) fn mark_ready(&self, name: &str) -> Result<()> {
        self.ready
            .signal()
            .map(|_| ())
            .with_context(|| format!("node {name}: signalling ready"))
    }
}

/// A node body's error as the pipeline's, with its whole chain of causes (the supervisor
/// adds the node's name).
pub(crate) fn as_pipeline_error(e: &anyhow::Error) -> pipeline::Error {
    pipeline::Error::Body(format!("{e:#}"))
}

/// Runs `body` with its environment: the readiness port is created first and outlives the
/// body's own ports (a signal is delivered from its memory).
fn with_env(
    ctx: &NodeContext,
    run: &RunConfig,
    shared: &Arc<Shared>,
    body: fn(&NodeContext, &Env) -> Result<()>,
) -> pipeline::Result<()> {
    let env = Env {
        run: run.clone(),
        shared: Arc::clone(shared),
        ready: ctx.ready_port()?,
    };
    body(ctx, &env).map_err(|e| as_pipeline_error(&e))
}

/// The real nodes by name, for threads and for node processes, sharing `shared`.
#[must_use]
pub fn registry(run: &RunConfig, shared: &Arc<Shared>) -> NodeRegistry {
    let mut registry = NodeRegistry::new();
    for name in NodeName::START_ORDER {
        let body: fn(&NodeContext, &Env) -> Result<()> = match name {
            NodeName::Recorder => recorder::run,
            NodeName::Robot => robot::run,
            NodeName::Retarget => retarget::run,
            NodeName::Learner => learner::run,
            NodeName::Source => source::run,
        };
        let (run, shared) = (run.clone(), Arc::clone(shared));
        registry = registry.with(name.as_str(), move |ctx| with_env(ctx, &run, &shared, body));
    }
    registry
}

/// The readiness handshake for a node that is not one of the registry's (an observer of the
/// run, e.g. `mimic`'s collector): call [`Ready::signal`] once every port it reads exists.
#[derive(Debug)]
pub struct Ready {
    port: ReadyPort,
}

impl Ready {
    /// The port of the node running in `ctx`.
    ///
    /// # Errors
    /// The pipeline's error if the port cannot be created.
    pub fn new(ctx: &NodeContext) -> pipeline::Result<Self> {
        Ok(Self {
            port: ctx.ready_port()?,
        })
    }

    /// Tells the supervisor this node is ready.
    ///
    /// # Errors
    /// The pipeline's error if the signal cannot be sent.
    pub fn signal(&self) -> pipeline::Result<()> {
        self.port.signal().map(|_| ()).map_err(|e| {
            pipeline::Error::Body(format!("signalling ready: {}", pipeline::chain(&e)))
        })
    }
}
