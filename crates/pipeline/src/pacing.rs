//! A fixed-rate pacer with absolute deadlines, and the counters of dropped and late frames.

use std::collections::BTreeMap;

use crate::clock::Clock;
use crate::error::{Error, Result};

/// The mocap rate (DESIGN.md): 120 frames per second.
pub const FRAME_RATE_HZ: u32 = 120;
/// One frame at [`FRAME_RATE_HZ`], in nanoseconds (8.33 ms): the end-to-end budget.
pub const FRAME_PERIOD_NS: u64 = 1_000_000_000 / FRAME_RATE_HZ as u64;

/// How the pacer spends the time between ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum PaceMode {
    /// Sleep until each tick's absolute deadline `start + k·period` (no drift).
    Realtime,
    /// Never sleep: ticks come as fast as the loop runs. Deadlines still advance by one period
    /// per tick, so stamping frames with [`Tick::deadline_ns`] gives the same capture times as
    /// a realtime run.
    Fast,
}

/// What a realtime pacer does when a tick starts a whole period or more late.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Overrun {
    /// Run every tick, back to back, until on schedule again (replay: no frame is skipped).
    CatchUp,
    /// Jump to the next future deadline; the ticks jumped over are counted as skipped
    /// (live sources: stale frames are worthless).
    Skip,
}

/// One tick of a [`Pacer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Tick number, 0 for the first; with [`Overrun::Skip`] it jumps over skipped ticks.
    pub index: u64,
    /// This tick's absolute deadline (`start + index·period`): the capture time to stamp.
    pub deadline_ns: u64,
    /// How late the tick started relative to its deadline (0 in fast mode).
    pub lateness_ns: u64,
    /// Ticks skipped just before this one ([`Overrun::Skip`]).
    pub skipped: u64,
}

/// Counters a pacer keeps; they only grow and are reported, never reset silently.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct PaceStats {
    /// Ticks delivered.
    pub ticks: u64,
    /// Ticks that started more than the tolerance after their deadline.
    pub late: u64,
    /// Ticks jumped over ([`Overrun::Skip`]).
    pub skipped: u64,
    /// Worst lateness seen, nanoseconds.
    pub max_lateness_ns: u64,
}

/// Paces a loop at a fixed period against absolute deadlines.
///
/// ```
/// use pipeline::{ManualClock, PaceMode, Pacer, Clock};
///
/// let clock = ManualClock::new(0);
/// let mut pacer = Pacer::builder().mode(PaceMode::Realtime).build(clock.now_ns())?;
/// let t0 = pacer.wait(&clock);
/// let t1 = pacer.wait(&clock);
/// assert_eq!(t1.deadline_ns - t0.deadline_ns, pipeline::FRAME_PERIOD_NS);
/// assert_eq!(pacer.stats().late, 0);
/// # Ok::<(), pipeline::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Pacer {
    period_ns: u64,
    tolerance_ns: u64,
    mode: PaceMode,
    overrun: Overrun,
    start_ns: u64,
    next_index: u64,
    stats: PaceStats,
}

/// Builder for [`Pacer`].
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `period_ns` | [`FRAME_PERIOD_NS`] | tick period | > 0 |
/// | `tolerance_ns` | period / 10 | lateness counted as late beyond this | < period |
/// | `mode` | [`PaceMode::Realtime`] | sleep to deadlines or run flat out | |
/// | `overrun` | [`Overrun::CatchUp`] | behaviour after a whole missed period | |
#[derive(Debug, Clone, Copy)]
#[must_use]
pub struct PacerBuilder {
    period_ns: u64,
    tolerance_ns: Option<u64>,
    mode: PaceMode,
    overrun: Overrun,
}

impl PacerBuilder {
    /// Tick period in nanoseconds.
    pub fn period_ns(mut self, period_ns: u64) -> Self {
        self.period_ns = period_ns;
        self
    }

    /// Lateness beyond which a tick counts as late.
    pub fn tolerance_ns(mut self, tolerance_ns: u64) -> Self {
        self.tolerance_ns = Some(tolerance_ns);
        self
    }

    /// Realtime or fast.
    pub fn mode(mut self, mode: PaceMode) -> Self {
        self.mode = mode;
        self
    }

    /// What to do after an overrun.
    pub fn overrun(mut self, overrun: Overrun) -> Self {
        self.overrun = overrun;
        self
    }

    /// A pacer whose tick 0 is due at `start_ns`.
    pub fn build(self, start_ns: u64) -> Result<Pacer> {
        if self.period_ns == 0 {
            return Err(Error::InvalidConfig {
                field: "period_ns",
                value: "0".into(),
                reason: "the period must be positive",
            });
        }
        let tolerance_ns = self.tolerance_ns.unwrap_or(self.period_ns / 10);
        if tolerance_ns >= self.period_ns {
            return Err(Error::InvalidConfig {
                field: "tolerance_ns",
                value: tolerance_ns.to_string(),
                reason: "the lateness tolerance must be shorter than the period",
            });
        }
        Ok(Pacer {
            period_ns: self.period_ns,
            tolerance_ns,
            mode: self.mode,
            overrun: self.overrun,
            start_ns,
            next_index: 0,
            stats: PaceStats::default(),
        })
    }
}

impl Pacer {
    /// A builder with the defaults in its table.
    pub fn builder() -> PacerBuilder {
        PacerBuilder {
            period_ns: FRAME_PERIOD_NS,
            tolerance_ns: None,
            mode: PaceMode::Realtime,
            overrun: Overrun::CatchUp,
        }
    }

    /// The period.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The mode.
    pub fn mode(&self) -> PaceMode {
        self.mode
    }

    fn deadline(&self, index: u64) -> u64 {
        self.start_ns
            .saturating_add(index.saturating_mul(self.period_ns))
    }

    /// Waits for the next tick (realtime: sleeps until its deadline) and returns it.
    pub fn wait(&mut self, clock: &dyn Clock) -> Tick {
        let mut index = self.next_index;
        let mut skipped = 0;
        let mut lateness_ns = 0;
        if self.mode == PaceMode::Realtime {
            let now = clock.now_ns();
            let deadline = self.deadline(index);
            if now < deadline {
                clock.sleep_until(deadline);
            }
            if self.overrun == Overrun::Skip && now >= deadline.saturating_add(self.period_ns) {
                // Jump to the latest deadline not after now.
                let behind = (now - deadline) / self.period_ns;
                skipped = behind;
                index += behind;
            }
            lateness_ns = clock.now_ns().saturating_sub(self.deadline(index));
        }
        self.next_index = index + 1;
        self.stats.ticks += 1;
        self.stats.skipped += skipped;
        if lateness_ns > self.tolerance_ns {
            self.stats.late += 1;
        }
        self.stats.max_lateness_ns = self.stats.max_lateness_ns.max(lateness_ns);
        Tick {
            index,
            deadline_ns: self.deadline(index),
            lateness_ns,
            skipped,
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> PaceStats {
        self.stats
    }
}

/// What a new sequence number says about a source's stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SeqEvent {
    /// First message seen from this source.
    First,
    /// The expected next number.
    InOrder,
    /// `missing` messages were lost before this one.
    Gap {
        /// How many sequence numbers were skipped.
        missing: u64,
    },
    /// The source started again from 0 (e.g. its process was restarted).
    Restart,
    /// A number at or below one already seen (duplicate or reordered).
    Stale,
}

/// Per-source counters of a [`SequenceTracker`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SourceStats {
    /// Messages received.
    pub received: u64,
    /// Messages missing (sum of gap sizes).
    pub missing: u64,
    /// Number of gaps.
    pub gaps: u64,
    /// Restarts from 0.
    pub restarts: u64,
    /// Duplicates or reordered messages.
    pub stale: u64,
    /// First sequence number seen (non-zero: the receiver joined late or lost the start).
    pub first_sequence: u64,
    /// Last sequence number seen.
    pub last_sequence: u64,
}

/// Counts lost, duplicate and restarted sequences per source.
///
/// ```
/// use pipeline::{SeqEvent, SequenceTracker};
///
/// let mut t = SequenceTracker::default();
/// assert_eq!(t.observe(7, 0), SeqEvent::First);
/// assert_eq!(t.observe(7, 1), SeqEvent::InOrder);
/// assert_eq!(t.observe(7, 4), SeqEvent::Gap { missing: 2 });
/// assert_eq!(t.total().missing, 2);
/// ```
#[derive(Debug, Clone, Default)]
pub struct SequenceTracker {
    sources: BTreeMap<u32, SourceStats>,
}

impl SequenceTracker {
    /// Records `sequence` from `source_id`.
    pub fn observe(&mut self, source_id: u32, sequence: u64) -> SeqEvent {
        let Some(s) = self.sources.get_mut(&source_id) else {
            self.sources.insert(
                source_id,
                SourceStats {
                    received: 1,
                    first_sequence: sequence,
                    last_sequence: sequence,
                    ..SourceStats::default()
                },
            );
            return SeqEvent::First;
        };
        s.received += 1;
        let expected = s.last_sequence.wrapping_add(1);
        let event = if sequence == expected {
            SeqEvent::InOrder
        } else if sequence > expected {
            let missing = sequence - expected;
            s.missing += missing;
            s.gaps += 1;
            SeqEvent::Gap { missing }
        } else if sequence == 0 {
            s.restarts += 1;
            SeqEvent::Restart
        } else {
            s.stale += 1;
            return SeqEvent::Stale;
        };
        s.last_sequence = sequence;
        event
    }

    /// Counters per source id.
    pub fn sources(&self) -> &BTreeMap<u32, SourceStats> {
        &self.sources
    }

    /// Counters summed over all sources (first/last sequence: minimum/maximum).
    pub fn total(&self) -> SourceStats {
        let init = SourceStats {
            first_sequence: if self.sources.is_empty() { 0 } else { u64::MAX },
            ..SourceStats::default()
        };
        self.sources.values().fold(init, |a, s| SourceStats {
            received: a.received + s.received,
            missing: a.missing + s.missing,
            gaps: a.gaps + s.gaps,
            restarts: a.restarts + s.restarts,
            stale: a.stale + s.stale,
            first_sequence: a.first_sequence.min(s.first_sequence),
            last_sequence: a.last_sequence.max(s.last_sequence),
        })
    }
}

/// Stamps the messages of one source with consecutive sequence numbers.
#[derive(Debug, Clone, Copy)]
pub struct Stamper {
    source_id: u32,
    next: u64,
}

impl Stamper {
    /// Sequence 0 next, for `source_id`.
    pub fn new(source_id: u32) -> Self {
        Self { source_id, next: 0 }
    }

    /// The next header, captured at `capture_time_ns`.
    pub fn stamp(&mut self, capture_time_ns: u64) -> crate::messages::Header {
        let h = crate::messages::Header::new(self.source_id, self.next, capture_time_ns);
        self.next += 1;
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::ManualClock;

    #[test]
    fn realtime_ticks_land_on_absolute_deadlines() {
        let clock = ManualClock::new(1_000);
        let mut p = Pacer::builder().period_ns(100).build(1_000).unwrap();
        for k in 0..5 {
            let t = p.wait(&clock);
            assert_eq!(t.deadline_ns, 1_000 + 100 * k);
            assert_eq!(clock.now_ns(), t.deadline_ns);
            // Work that takes less than a period does not shift later deadlines.
            clock.advance(std::time::Duration::from_nanos(37));
        }
        assert_eq!(p.stats().late, 0);
    }

    #[test]
    fn a_stall_is_counted_late_and_caught_up() {
        let clock = ManualClock::new(0);
        let mut p = Pacer::builder().period_ns(100).build(0).unwrap();
        p.wait(&clock);
        clock.advance(std::time::Duration::from_nanos(350));
        let t = p.wait(&clock);
        assert_eq!((t.index, t.lateness_ns), (1, 250));
        let t = p.wait(&clock);
        assert_eq!((t.index, t.lateness_ns), (2, 150));
        let t = p.wait(&clock);
        assert_eq!((t.index, t.lateness_ns), (3, 50));
        let t = p.wait(&clock);
        assert_eq!((t.index, t.lateness_ns), (4, 0));
        assert_eq!(p.stats().late, 3);
        assert_eq!(p.stats().max_lateness_ns, 250);
    }

    #[test]
    fn skip_mode_counts_the_ticks_it_drops() {
        let clock = ManualClock::new(0);
        let mut p = Pacer::builder()
            .period_ns(100)
            .overrun(Overrun::Skip)
            .build(0)
            .unwrap();
        p.wait(&clock);
        clock.advance(std::time::Duration::from_nanos(350));
        let t = p.wait(&clock);
        assert_eq!((t.index, t.skipped, t.lateness_ns), (3, 2, 50));
        assert_eq!(p.stats().skipped, 2);
    }

    #[test]
    fn fast_mode_never_sleeps_but_keeps_virtual_deadlines() {
        let clock = ManualClock::new(0);
        let mut p = Pacer::builder().mode(PaceMode::Fast).build(500).unwrap();
        let a = p.wait(&clock);
        let b = p.wait(&clock);
        assert_eq!(clock.now_ns(), 0);
        assert_eq!(b.deadline_ns - a.deadline_ns, FRAME_PERIOD_NS);
        assert_eq!(a.deadline_ns, 500);
    }

    #[test]
    fn bad_periods_are_rejected() {
        assert!(Pacer::builder().period_ns(0).build(0).is_err());
        assert!(
            Pacer::builder()
                .period_ns(10)
                .tolerance_ns(10)
                .build(0)
                .is_err()
        );
    }

    #[test]
    fn sequence_restarts_and_duplicates_are_told_apart() {
        let mut t = SequenceTracker::default();
        t.observe(1, 5);
        assert_eq!(t.observe(1, 5), SeqEvent::Stale);
        assert_eq!(t.observe(1, 0), SeqEvent::Restart);
        assert_eq!(t.observe(1, 1), SeqEvent::InOrder);
        assert_eq!(t.observe(2, 9), SeqEvent::First);
        let s = t.total();
        assert_eq!((s.received, s.restarts, s.stale, s.missing), (5, 1, 1, 0));
    }

    proptest::proptest! {
        #[test]
        fn missing_counts_exactly_the_dropped_numbers(keep in proptest::collection::vec(proptest::bool::ANY, 1..200)) {
            let mut t = SequenceTracker::default();
            let sent: Vec<u64> = (0..keep.len() as u64).collect();
            let received: Vec<u64> = sent.iter().copied().zip(&keep).filter(|(_, k)| **k).map(|(s, _)| s).collect();
            for &s in &received {
                t.observe(0, s);
            }
            if let (Some(first), Some(last)) = (received.first(), received.last()) {
                let expected_missing = (last - first + 1) - received.len() as u64;
                proptest::prop_assert_eq!(t.total().missing, expected_missing);
                proptest::prop_assert_eq!(t.total().received, received.len() as u64);
            }
        }
    }
}
