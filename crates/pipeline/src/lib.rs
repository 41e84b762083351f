//! Transport, pacing and logging for the hoapimit real-time pipeline (paper Fig. 1).
//!
//! - messages ([`MocapFrame`], [`RobotCommand`], …): fixed-layout `#[repr(C)]` payloads for every service (documented byte by
//!   byte in `MESSAGES.md`, so a mocap bridge in any language can publish frames).
//! - transport ([`Bus`], [`Publisher`], [`Subscriber`]): iceoryx2 services under a configurable prefix, publishers, sequence-checking
//!   subscribers, event-driven (WaitSet) or busy-spin waiting, dead-node cleanup.
//! - nodes ([`NodeRegistry`], [`Supervisor`]): node bodies that run as threads or as child processes, and their supervision.
//! - [`Clock`] and [`Pacer`]: injected time, a 120 Hz pacer with absolute deadlines, and
//!   counters of late and lost frames.
//! - [`record`]: MCAP recording (Foxglove channels, our JSON channels, bit-exact raw channels)
//!   and a reader that replays the recorded inputs.
//! - [`ReadyPort`] / [`ReadyWatch`]: the readiness handshake (a supervisor starts the source only once every
//!   consumer's ports exist).
//! - [`latency`]: latency statistics against the 8.33 ms frame budget.
//!
//! ```
//! use pipeline::{Bus, BusConfig, Header, MocapFrame};
//!
//! // Every bus (and so every test) has its own prefix: /dev/shm is shared machine-wide.
//! let bus = Bus::new(BusConfig::new(BusConfig::unique_prefix("doc")))?;
//! let node = bus.node("example")?;
//! let subscriber = node.subscriber::<MocapFrame>()?;
//! let publisher = node.publisher::<MocapFrame>()?;
//! let frame = MocapFrame::robot_joints(Header::new(1, 0, 42), [0.0; 9]);
//! publisher.send(&frame)?;
//! assert_eq!(subscriber.receive()?, Some(frame));
//! assert_eq!(subscriber.total_stats().missing, 0);
//! drop((subscriber, publisher, node));
//! bus.retire()?; // a throwaway prefix leaves nothing behind in /dev/shm
//! # Ok::<(), pipeline::Error>(())
//! ```

mod clock;
mod error;
pub mod latency;
mod messages;
mod node;
mod pacing;
mod ready;
pub mod record;
mod transport;
mod wire;

pub use clock::{Clock, ManualClock, WallClock};
pub use error::{Error, Result, chain};
pub use messages::*;
pub use node::{
    ENV_BUS, ENV_NODE, NodeBody, NodeHandle, NodeRegistry, NodeStatus, Supervisor, child_main,
};
pub use pacing::{
    FRAME_PERIOD_NS, FRAME_RATE_HZ, Overrun, PaceMode, PaceStats, Pacer, SeqEvent, SequenceTracker,
    SourceStats, Stamper, Tick,
};
pub use ready::{READY_NAME_BYTES, READY_SERVICE, ReadyPort, ReadySignal, ReadyWatch};
pub use transport::{
    Bus, BusConfig, CleanupReport, Input, Liveness, NodeContext, NodeInfo, Publisher, StopFlag,
    Subscriber, WaitMode, Wake,
};
pub use wire::{FieldLayout, Wire};

/// The iceoryx2 version this crate is built against, re-exported for bridges and tests.
pub use iceoryx2;
/// The MCAP library, re-exported for readers of our logs.
pub use mcap;
