//! Latency statistics against the 120 Hz frame budget, for benchmarks and reports.

use crate::pacing::FRAME_PERIOD_NS;

/// Collected latencies in nanoseconds.
#[derive(Debug, Clone, Default)]
pub struct LatencyStats {
    samples: Vec<u64>,
}

/// Percentiles of a [`LatencyStats`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct LatencySummary {
    /// Number of samples.
    pub count: usize,
    /// Median, ns.
    pub p50_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// 99.9th percentile, ns.
    pub p999_ns: u64,
    /// Maximum, ns.
    pub max_ns: u64,
    /// The budget compared against, ns (one frame at 120 Hz).
    pub budget_ns: u64,
}

impl LatencyStats {
    /// Room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            samples: Vec::with_capacity(n),
        }
    }

    /// Adds one latency.
    pub fn record(&mut self, ns: u64) {
        self.samples.push(ns);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Nearest-rank percentiles; `None` without samples.
    pub fn summary(&self) -> Option<LatencySummary> {
        if self.samples.is_empty() {
            return None;
        }
        let mut s = self.samples.clone();
        s.sort_unstable();
        let rank = |p: f64| {
            let r = (p * s.len() as f64).ceil() as usize;
            s[r.clamp(1, s.len()) - 1]
        };
        Some(LatencySummary {
            count: s.len(),
            p50_ns: rank(0.50),
            p99_ns: rank(0.99),
            p999_ns: rank(0.999),
            max_ns: s[s.len() - 1],
            budget_ns: FRAME_PERIOD_NS,
        })
    }
}

impl std::fmt::Display for LatencySummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let cell = |ns: u64| {
            format!(
                "{:>9.1} µs ({:>6.3} % of budget)",
                ns as f64 / 1e3,
                100.0 * ns as f64 / self.budget_ns as f64
            )
        };
        write!(
            f,
            "n={} p50={} p99={} p99.9={} max={} budget={:.2} ms",
            self.count,
            cell(self.p50_ns),
            cell(self.p99_ns),
            cell(self.p999_ns),
            cell(self.max_ns),
            self.budget_ns as f64 / 1e6
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let mut l = LatencyStats::default();
        assert!(l.summary().is_none());
        for ns in 1..=1000 {
            l.record(ns);
        }
        let s = l.summary().unwrap();
        assert_eq!(
            (s.p50_ns, s.p99_ns, s.p999_ns, s.max_ns),
            (500, 990, 999, 1000)
        );
        assert_eq!(s.budget_ns, 8_333_333);
    }
}
