//! Time, handed in (STYLE.md §4): a [`Clock`] trait, the one wall-clock implementation, and a
//! manual clock for tests and deterministic headless runs.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// A source of time in nanoseconds.
///
/// Timestamps are `u64` nanoseconds: since the Unix epoch for [`WallClock`], since whatever the
/// test chose for [`ManualClock`]. Within one clock they never go backwards.
pub trait Clock: Send + Sync {
    /// The current time in nanoseconds.
    fn now_ns(&self) -> u64;

    /// Blocks until [`Clock::now_ns`] is at least `deadline_ns` (returns at once if it is).
    fn sleep_until(&self, deadline_ns: u64);
}

impl<C: Clock + ?Sized> Clock for Arc<C> {
    fn now_ns(&self) -> u64 {
        (**self).now_ns()
    }

    fn sleep_until(&self, deadline_ns: u64) {
        (**self).sleep_until(deadline_ns);
    }
}

/// The real clock: Unix-epoch nanoseconds that advance monotonically.
///
/// It reads the system (real-time) clock once, at construction, and from then on adds the
/// monotonic time elapsed, so it never jumps when NTP steps the system clock. Two processes'
/// wall clocks agree to within the time between the two reads at construction (well under a
/// microsecond), which is what lets a subscriber in another process measure the latency of a
/// frame stamped by its publisher.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    origin: Instant,
    origin_unix_ns: u64,
}

impl WallClock {
    /// A wall clock anchored now.
    // This is the pipeline's one reader of the system clocks (clippy.toml bans them elsewhere):
    // everything else gets time from a `Clock` so that a log replays bit for bit.
    #[allow(clippy::disallowed_methods)]
    pub fn new() -> Self {
        let origin = Instant::now();
        let origin_unix_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
        Self {
            origin,
            origin_unix_ns,
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now_ns(&self) -> u64 {
        let elapsed = u64::try_from(self.origin.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.origin_unix_ns.saturating_add(elapsed)
    }

    fn sleep_until(&self, deadline_ns: u64) {
        // `thread::sleep` may wake early on some platforms: loop until the deadline passed.
        loop {
            let now = self.now_ns();
            if now >= deadline_ns {
                return;
            }
            std::thread::sleep(Duration::from_nanos(deadline_ns - now));
        }
    }
}

/// A clock that moves only when told: `sleep_until` jumps it forward instead of waiting.
///
/// Clones share the same time, so a test can hold one and hand another to a node.
#[derive(Debug, Clone, Default)]
pub struct ManualClock {
    now: Arc<AtomicU64>,
}

impl ManualClock {
    /// A manual clock at `start_ns`.
    pub fn new(start_ns: u64) -> Self {
        Self {
            now: Arc::new(AtomicU64::new(start_ns)),
        }
    }

    /// Moves the clock forward by `by`.
    pub fn advance(&self, by: Duration) {
        let by = u64::try_from(by.as_nanos()).unwrap_or(u64::MAX);
        self.now
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |t| {
                Some(t.saturating_add(by))
            })
            .ok();
    }

    /// Sets the clock to `t_ns` if that is later than now (it never goes backwards).
    pub fn set(&self, t_ns: u64) {
        self.now.fetch_max(t_ns, Ordering::AcqRel);
    }
}

impl Clock for ManualClock {
    fn now_ns(&self) -> u64 {
        self.now.load(Ordering::Acquire)
    }

    fn sleep_until(&self, deadline_ns: u64) {
        self.set(deadline_ns);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_clock_never_goes_backwards() {
        let c = ManualClock::new(100);
        c.set(50);
        assert_eq!(c.now_ns(), 100);
        c.advance(Duration::from_nanos(5));
        c.sleep_until(90);
        assert_eq!(c.now_ns(), 105);
        c.sleep_until(200);
        assert_eq!(c.now_ns(), 200);
    }

    #[test]
    fn manual_clock_clones_share_time() {
        let a = ManualClock::new(0);
        let b = a.clone();
        a.advance(Duration::from_millis(1));
        assert_eq!(b.now_ns(), 1_000_000);
    }

    #[test]
    fn wall_clock_is_monotonic_and_near_unix_time() {
        let c = WallClock::new();
        let a = c.now_ns();
        let b = c.now_ns();
        assert!(b >= a);
        // After 2020-01-01: the anchor really is Unix time.
        assert!(a > 1_577_836_800_000_000_000);
        c.sleep_until(b + 1_000_000);
        assert!(c.now_ns() >= b + 1_000_000);
    }
}
