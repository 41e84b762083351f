//! Action segmentation (paper §II-A): "the system begins recording human motions and object
//! motions when the human starts moving. When the human stops, models are trained".
//!
//! Two modes. **Manual**: the teacher's keys start and stop a demonstration (what the paper
//! used for its results). **Automatic**: "Automatic segmentation computes the variance of
//! each human DOF over a sliding window, and compares each DOF's variance to a threshold.
//! When all DOF variances fall below threshold, the human is no longer considered moving."
//! We add the hysteresis a noisy stream needs: moving starts when *any* DOF's variance
//! exceeds `threshold_on` for `min_moving_frames` frames in a row, and ends when *every*
//! DOF's variance stays below `threshold_off` (≤ `threshold_on`) for `min_still_frames`
//! frames. In automatic mode the keys still work, as overrides.
//!
//! The window is a ring buffer of the last W frames with windowed Welford sums (mean and
//! M2 updated by replacing the oldest frame), recomputed exactly from the ring every W
//! frames so that rounding cannot drift over a long session. Outside a segment a frame costs
//! O(D) and no allocation; inside one it is appended to a buffer that keeps its capacity
//! from one segment to the next.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_finite};

/// How segment boundaries are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum SegmentationMode {
    /// Only the teacher's start/stop keys (the paper's results, §II-A).
    #[default]
    Manual,
    /// Windowed variance of every DOF against the thresholds; keys act as overrides.
    Automatic,
}

/// What opened or closed a segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Trigger {
    /// A start/stop key (or an explicit call).
    Manual,
    /// The variance detector.
    Automatic,
}

/// Why a segment was dropped instead of being handed on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DiscardReason {
    /// Fewer frames than `min_segment_frames` (a twitch, or start and stop pressed together).
    TooShort {
        /// The configured minimum.
        min: usize,
    },
    /// More frames than `max_segment_frames` (e.g. a forgotten stop key).
    TooLong {
        /// The configured maximum.
        max: usize,
    },
}

/// Settings of a [`Segmenter`]. Build with [`SegmenterConfig::builder`]:
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `mode` | `Manual` | keys only, or the variance detector (§II-A) | — |
/// | `dim` | 9 | values per frame (the robot DOF, §II-A) | ≥ 1 |
/// | `window` | 12 | W, frames in the sliding variance window (0.1 s at 120 Hz) | 2..=4096 |
/// | `threshold_on` | 4e-4 rad² | a DOF moves when its window variance exceeds this | finite, > 0 |
/// | `threshold_off` | 1e-4 rad² | still when every DOF's variance is below this | finite, (0, `threshold_on`] |
/// | `min_moving_frames` | 2 | consecutive moving frames before a segment starts | ≥ 1 |
/// | `min_still_frames` | 6 | consecutive still frames before it ends | ≥ 1 |
/// | `margin` | 2 | rest frames kept before the detected start and after the detected stop | `margin + min_moving_frames ≤ window` |
/// | `min_segment_frames` | 12 | shorter segments are discarded | ≥ 2 |
/// | `max_segment_frames` | 7200 | longer segments are discarded (1 min at 120 Hz) | ≥ `min_segment_frames` |
///
/// The variance is the window's population variance Σ(x − x̄)²/W. With the defaults a
/// stationary teacher (mocap noise ~0.5°, variance ~8e-5 rad²) is still, and any motion
/// faster than ~0.6 rad/s is detected within two or three frames.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SegmenterConfigBuilder", into = "SegmenterConfigBuilder")]
pub struct SegmenterConfig {
    mode: SegmentationMode,
    dim: usize,
    window: usize,
    threshold_on: f64,
    threshold_off: f64,
    min_moving_frames: usize,
    min_still_frames: usize,
    margin: usize,
    min_segment_frames: usize,
    max_segment_frames: usize,
}

impl Default for SegmenterConfig {
    fn default() -> Self {
        let b = SegmenterConfigBuilder::default();
        Self {
            mode: b.mode,
            dim: b.dim,
            window: b.window,
            threshold_on: b.threshold_on,
            threshold_off: b.threshold_off,
            min_moving_frames: b.min_moving_frames,
            min_still_frames: b.min_still_frames,
            margin: b.margin,
            min_segment_frames: b.min_segment_frames,
            max_segment_frames: b.max_segment_frames,
        }
    }
}

impl SegmenterConfig {
    /// A builder holding the defaults of the table above.
    pub fn builder() -> SegmenterConfigBuilder {
        SegmenterConfigBuilder::default()
    }
    /// Manual or automatic.
    #[must_use]
    pub fn mode(&self) -> SegmentationMode {
        self.mode
    }
    /// Values per frame.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// W, frames in the variance window.
    #[must_use]
    pub fn window(&self) -> usize {
        self.window
    }
    /// Variance above which a DOF is moving.
    #[must_use]
    pub fn threshold_on(&self) -> f64 {
        self.threshold_on
    }
    /// Variance below which every DOF must fall for the teacher to be still.
    #[must_use]
    pub fn threshold_off(&self) -> f64 {
        self.threshold_off
    }
    /// Consecutive moving frames before a start.
    #[must_use]
    pub fn min_moving_frames(&self) -> usize {
        self.min_moving_frames
    }
    /// Consecutive still frames before an end.
    #[must_use]
    pub fn min_still_frames(&self) -> usize {
        self.min_still_frames
    }
    /// Rest frames kept at either end of an automatic segment.
    #[must_use]
    pub fn margin(&self) -> usize {
        self.margin
    }
    /// Shortest segment handed on.
    #[must_use]
    pub fn min_segment_frames(&self) -> usize {
        self.min_segment_frames
    }
    /// Longest segment handed on.
    #[must_use]
    pub fn max_segment_frames(&self) -> usize {
        self.max_segment_frames
    }
}

/// Consuming builder for [`SegmenterConfig`]; [`build`](Self::build) checks every range.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[must_use]
pub struct SegmenterConfigBuilder {
    mode: SegmentationMode,
    dim: usize,
    window: usize,
    threshold_on: f64,
    threshold_off: f64,
    min_moving_frames: usize,
    min_still_frames: usize,
    margin: usize,
    min_segment_frames: usize,
    max_segment_frames: usize,
}

impl Default for SegmenterConfigBuilder {
    fn default() -> Self {
        Self {
            mode: SegmentationMode::Manual,
            dim: vocabulary::NUM_DOF,
            window: 12,
            threshold_on: 4e-4,
            threshold_off: 1e-4,
            min_moving_frames: 2,
            min_still_frames: 6,
            margin: 2,
            min_segment_frames: 12,
            max_segment_frames: 7200,
        }
    }
}

impl SegmenterConfigBuilder {
    /// Manual or automatic.
    pub fn mode(mut self, mode: SegmentationMode) -> Self {
        self.mode = mode;
        self
    }
    /// Values per frame.
    pub fn dim(mut self, dim: usize) -> Self {
        self.dim = dim;
        self
    }
    /// W, frames in the variance window.
    pub fn window(mut self, frames: usize) -> Self {
        self.window = frames;
        self
    }
    /// Variance above which a DOF is moving.
    pub fn threshold_on(mut self, variance: f64) -> Self {
        self.threshold_on = variance;
        self
    }
    /// Variance below which every DOF must fall for the teacher to be still.
    pub fn threshold_off(mut self, variance: f64) -> Self {
        self.threshold_off = variance;
        self
    }
    /// Consecutive moving frames before a start.
    pub fn min_moving_frames(mut self, frames: usize) -> Self {
        self.min_moving_frames = frames;
        self
    }
    /// Consecutive still frames before an end.
    pub fn min_still_frames(mut self, frames: usize) -> Self {
        self.min_still_frames = frames;
        self
    }
    /// Rest frames kept at either end of an automatic segment.
    pub fn margin(mut self, frames: usize) -> Self {
        self.margin = frames;
        self
    }
    /// Shortest segment handed on.
    pub fn min_segment_frames(mut self, frames: usize) -> Self {
        self.min_segment_frames = frames;
        self
    }
    /// Longest segment handed on.
    pub fn max_segment_frames(mut self, frames: usize) -> Self {
        self.max_segment_frames = frames;
        self
    }

    /// Check every setting against the table of [`SegmenterConfig`].
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the setting.
    pub fn build(self) -> Result<SegmenterConfig> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        if self.dim == 0 {
            return bad("segmenter.dim", "must be ≥ 1".into());
        }
        if !(2..=4096).contains(&self.window) {
            return bad(
                "segmenter.window",
                format!("{} must be in 2..=4096", self.window),
            );
        }
        let (on, off) = (self.threshold_on, self.threshold_off);
        if !(on.is_finite() && on > 0.0) {
            return bad(
                "segmenter.threshold_on",
                format!("{on} must be finite and > 0"),
            );
        }
        if !(off.is_finite() && off > 0.0 && off <= on) {
            return bad(
                "segmenter.threshold_off",
                format!("{off} must be finite, > 0 and ≤ threshold_on ({on})"),
            );
        }
        if self.min_moving_frames == 0 {
            return bad("segmenter.min_moving_frames", "must be ≥ 1".into());
        }
        if self.min_still_frames == 0 {
            return bad("segmenter.min_still_frames", "must be ≥ 1".into());
        }
        if self.margin + self.min_moving_frames > self.window {
            return bad(
                "segmenter.margin",
                format!(
                    "margin {} + min_moving_frames {} must be ≤ window {} (the ring holds the frames before a start)",
                    self.margin, self.min_moving_frames, self.window
                ),
            );
        }
        if self.min_segment_frames < 2 {
            return bad("segmenter.min_segment_frames", "must be ≥ 2".into());
        }
        if self.max_segment_frames < self.min_segment_frames {
            return bad(
                "segmenter.max_segment_frames",
                format!(
                    "{} must be ≥ min_segment_frames ({})",
                    self.max_segment_frames, self.min_segment_frames
                ),
            );
        }
        Ok(SegmenterConfig {
            mode: self.mode,
            dim: self.dim,
            window: self.window,
            threshold_on: on,
            threshold_off: off,
            min_moving_frames: self.min_moving_frames,
            min_still_frames: self.min_still_frames,
            margin: self.margin,
            min_segment_frames: self.min_segment_frames,
            max_segment_frames: self.max_segment_frames,
        })
    }
}

impl From<SegmenterConfig> for SegmenterConfigBuilder {
    fn from(c: SegmenterConfig) -> Self {
        Self {
            mode: c.mode,
            dim: c.dim,
            window: c.window,
            threshold_on: c.threshold_on,
            threshold_off: c.threshold_off,
            min_moving_frames: c.min_moving_frames,
            min_still_frames: c.min_still_frames,
            margin: c.margin,
            min_segment_frames: c.min_segment_frames,
            max_segment_frames: c.max_segment_frames,
        }
    }
}

impl TryFrom<SegmenterConfigBuilder> for SegmenterConfig {
    type Error = Error;
    fn try_from(b: SegmenterConfigBuilder) -> Result<Self> {
        b.build()
    }
}

/// A closed demonstration: the joint frames from `start_frame` to `end_frame` inclusive.
#[derive(Clone, PartialEq)]
pub struct Segment {
    /// Index (in frames pushed to the segmenter) of the first frame.
    pub start_frame: u64,
    /// Index of the last frame.
    pub end_frame: u64,
    /// Capture time of the first frame.
    pub start_ns: u64,
    /// Capture time of the last frame.
    pub end_ns: u64,
    /// What opened it.
    pub started_by: Trigger,
    /// What closed it.
    pub ended_by: Trigger,
    dim: usize,
    frames: Vec<f64>,
}

impl std::fmt::Debug for Segment {
    // The frames would drown the boundaries in test failures and logs.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Segment")
            .field("start_frame", &self.start_frame)
            .field("end_frame", &self.end_frame)
            .field("start_ns", &self.start_ns)
            .field("end_ns", &self.end_ns)
            .field("started_by", &self.started_by)
            .field("ended_by", &self.ended_by)
            .field("frames", &format_args!("{} × {}", self.len(), self.dim))
            .finish()
    }
}

impl Segment {
    /// Number of frames.
    #[must_use]
    pub fn len(&self) -> usize {
        self.frames.len() / self.dim
    }
    /// Always false: a handed-on segment has at least `min_segment_frames` frames.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
    /// Values per frame.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// The frames, frame-major.
    #[must_use]
    pub fn frames(&self) -> &[f64] {
        &self.frames
    }
    /// The frames as an HMM observation sequence (§II-A: "a sequence of length T").
    ///
    /// # Errors
    /// Only if the frames were not valid, which [`Segmenter::push`] rules out.
    pub fn into_sequence(self) -> Result<hmm::Sequence> {
        Ok(hmm::Sequence::from_flat(self.dim, self.frames)?)
    }
}

/// A boundary found by the segmenter.
#[derive(Clone, Debug, PartialEq)]
pub enum SegmentEvent {
    /// A demonstration began at frame `frame` (for a key press: the next frame to arrive).
    Started {
        /// Index of its first frame.
        frame: u64,
        /// Capture time of that frame (for a key press: the time of the key).
        capture_ns: u64,
        /// Key or detector.
        trigger: Trigger,
    },
    /// A demonstration ended and is long enough to learn from.
    Ended(Segment),
    /// A demonstration ended but was dropped.
    Discarded {
        /// Index of its first frame.
        start_frame: u64,
        /// Its length in frames.
        n_frames: usize,
        /// Why.
        reason: DiscardReason,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Idle,
    /// `moved`: the detector saw motion in it. A segment opened by a key during rest is not
    /// closed by the detector before the teacher has moved.
    InSegment {
        start: u64,
        trigger: Trigger,
        moved: bool,
    },
}

/// Frame-by-frame segmentation of the teacher's joint stream (§II-A). Plain data: no clock
/// (capture times are handed in), no threads.
#[derive(Clone, Debug, PartialEq)]
pub struct Segmenter {
    config: SegmenterConfig,
    /// The last W frames; frame j lives in slot j mod W.
    ring: Vec<f64>,
    ring_ns: Vec<u64>,
    filled: usize,
    mean: Vec<f64>,
    m2: Vec<f64>,
    variance: Vec<f64>,
    since_recompute: usize,
    frames: u64,
    state: State,
    /// Automatic starts need a still window first (at start-up, after a key stop, after a
    /// too-long segment): a teacher already moving is mid-action.
    armed: bool,
    moving_run: usize,
    first_moving: u64,
    still_run: usize,
    first_still: u64,
    segment: Vec<f64>,
    segment_ns: Vec<u64>,
}

impl Segmenter {
    /// A segmenter with an empty window. All buffers are allocated here.
    #[must_use]
    pub fn new(config: SegmenterConfig) -> Self {
        let (w, d) = (config.window, config.dim);
        Self {
            config,
            ring: vec![0.0; w * d],
            ring_ns: vec![0; w],
            filled: 0,
            mean: vec![0.0; d],
            m2: vec![0.0; d],
            variance: vec![0.0; d],
            since_recompute: 0,
            frames: 0,
            state: State::Idle,
            armed: false,
            moving_run: 0,
            first_moving: 0,
            still_run: 0,
            first_still: 0,
            segment: Vec::new(),
            segment_ns: Vec::new(),
        }
    }

    /// The settings.
    #[must_use]
    pub fn config(&self) -> &SegmenterConfig {
        &self.config
    }

    /// Frames pushed so far (the index the next frame gets).
    #[must_use]
    pub fn frames_seen(&self) -> u64 {
        self.frames
    }

    /// Whether a demonstration is open.
    #[must_use]
    pub fn in_segment(&self) -> bool {
        matches!(self.state, State::InSegment { .. })
    }

    /// Frames of the open demonstration so far (frame-major; empty when none is open).
    #[must_use]
    pub fn open_frames(&self) -> &[f64] {
        &self.segment
    }

    /// Each DOF's population variance over the window (zeros until W frames arrived).
    #[must_use]
    pub fn variances(&self) -> &[f64] {
        &self.variance
    }

    /// Whether the window holds W frames, so the detector is running.
    #[must_use]
    pub fn window_full(&self) -> bool {
        self.filled == self.config.window
    }

    /// Empties the variance window (e.g. after a gap in the stream, such as a mode switch
    /// that stopped feeding frames). An open segment stays open.
    pub fn reset_window(&mut self) {
        self.filled = 0;
        self.since_recompute = 0;
        self.mean.iter_mut().for_each(|v| *v = 0.0);
        self.m2.iter_mut().for_each(|v| *v = 0.0);
        self.variance.iter_mut().for_each(|v| *v = 0.0);
        self.armed = false;
        self.moving_run = 0;
        self.still_run = 0;
    }

    /// The teacher's start key: opens a demonstration at the next frame. `None` if one is
    /// already open.
    pub fn start(&mut self, capture_ns: u64) -> Option<SegmentEvent> {
        if self.in_segment() {
            return None;
        }
        self.segment.clear();
        self.segment_ns.clear();
        self.state = State::InSegment {
            start: self.frames,
            trigger: Trigger::Manual,
            moved: false,
        };
        self.still_run = 0;
        Some(SegmentEvent::Started {
            frame: self.frames,
            capture_ns,
            trigger: Trigger::Manual,
        })
    }

    /// The teacher's stop key: closes the open demonstration after the last frame pushed.
    /// `None` if none is open.
    pub fn stop(&mut self) -> Option<SegmentEvent> {
        if !self.in_segment() {
            return None;
        }
        // A key stop while the teacher may still be moving: wait for stillness before an
        // automatic start.
        self.armed = false;
        self.moving_run = 0;
        let n = self.segment_ns.len();
        Some(self.finish(n, Trigger::Manual))
    }

    /// Feeds one frame captured at `capture_ns`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`] or [`Error::Absurd`] (beyond
    /// ±[`hmm::MAX_ABS_VALUE`]); the segmenter is unchanged.
    pub fn push(&mut self, capture_ns: u64, frame: &[f64]) -> Result<Option<SegmentEvent>> {
        let d = self.config.dim;
        if frame.len() != d {
            return Err(Error::DimensionMismatch {
                input: "segmenter frame",
                expected: d,
                got: frame.len(),
            });
        }
        check_finite("segmenter frame", frame)?;
        let w = self.config.window;
        let idx = self.frames;
        self.frames += 1;
        let slot = (idx % w as u64) as usize;
        self.update_window(slot, frame);
        self.ring_ns[slot] = capture_ns;

        if self.in_segment() {
            self.segment.extend_from_slice(frame);
            self.segment_ns.push(capture_ns);
        }
        let mut event = None;
        if self.config.mode == SegmentationMode::Automatic && self.window_full() {
            event = self.detect(idx);
        }
        if event.is_none()
            && let State::InSegment { start, .. } = self.state
            && self.segment_ns.len() > self.config.max_segment_frames
        {
            let n_frames = self.segment_ns.len();
            self.end_without_segment();
            self.armed = false;
            event = Some(SegmentEvent::Discarded {
                start_frame: start,
                n_frames,
                reason: DiscardReason::TooLong {
                    max: self.config.max_segment_frames,
                },
            });
        }
        Ok(event)
    }

    /// Windowed Welford update with `frame` replacing the one in `slot` (§II-A variances).
    fn update_window(&mut self, slot: usize, frame: &[f64]) {
        let (w, d) = (self.config.window, self.config.dim);
        let old = &mut self.ring[slot * d..(slot + 1) * d];
        if self.filled < w {
            let n = (self.filled + 1) as f64;
            for ((&x, mean), m2) in frame.iter().zip(&mut self.mean).zip(&mut self.m2) {
                let delta = x - *mean;
                *mean += delta / n;
                *m2 += delta * (x - *mean);
            }
            self.filled += 1;
        } else {
            let n = w as f64;
            for (((&x, &y), mean), m2) in frame
                .iter()
                .zip(old.iter())
                .zip(&mut self.mean)
                .zip(&mut self.m2)
            {
                let m_old = *mean;
                let m_new = m_old + (x - y) / n;
                *m2 += (x - y) * ((x - m_new) + (y - m_old));
                *mean = m_new;
            }
        }
        old.copy_from_slice(frame);
        self.since_recompute += 1;
        if self.since_recompute >= w {
            // Exact two-pass recomputation once per W frames: O(D) per frame amortised, and
            // the running sums can never drift (a long session is millions of frames).
            self.recompute();
        }
        let n = self.filled as f64;
        for (m2, var) in self.m2.iter_mut().zip(&mut self.variance) {
            *m2 = m2.max(0.0);
            *var = *m2 / n;
        }
    }

    fn recompute(&mut self) {
        let d = self.config.dim;
        let n = self.filled;
        self.since_recompute = 0;
        if n == 0 {
            return;
        }
        // The window holds frames `first..frames`, frame j in slot j mod W.
        let w = self.config.window as u64;
        let first = self.frames - n as u64;
        for k in 0..d {
            let mut sum = 0.0;
            for j in first..self.frames {
                sum += self.ring[(j % w) as usize * d + k];
            }
            let mean = sum / n as f64;
            let mut m2 = 0.0;
            for j in first..self.frames {
                let e = self.ring[(j % w) as usize * d + k] - mean;
                m2 += e * e;
            }
            self.mean[k] = mean;
            self.m2[k] = m2;
        }
    }

    fn detect(&mut self, idx: u64) -> Option<SegmentEvent> {
        let (on, off) = (self.config.threshold_on, self.config.threshold_off);
        let moving = self.variance.iter().any(|&v| v > on);
        let still = self.variance.iter().all(|&v| v < off);
        match self.state {
            State::Idle => {
                if still {
                    self.armed = true;
                }
                if moving && self.armed {
                    if self.moving_run == 0 {
                        self.first_moving = idx;
                    }
                    self.moving_run += 1;
                } else {
                    self.moving_run = 0;
                }
                if self.moving_run >= self.config.min_moving_frames {
                    self.moving_run = 0;
                    return Some(self.open_automatic(idx));
                }
                None
            }
            State::InSegment {
                start,
                trigger,
                moved,
            } => {
                if moving && !moved {
                    self.state = State::InSegment {
                        start,
                        trigger,
                        moved: true,
                    };
                }
                if !(moved || moving) {
                    return None;
                }
                if still {
                    if self.still_run == 0 {
                        self.first_still = idx;
                    }
                    self.still_run += 1;
                } else {
                    self.still_run = 0;
                }
                if self.still_run < self.config.min_still_frames {
                    return None;
                }
                // The first all-still window ended at `first_still`; the motion stopped about
                // W − 1 frames before it, where that window began. Keep `margin` rest frames.
                let w = self.config.window as u64;
                let stop = (self.first_still + 1).saturating_sub(w) + self.config.margin as u64;
                let stop = stop.clamp(start, idx);
                let keep = (stop - start + 1) as usize;
                self.armed = true;
                Some(self.finish(keep.min(self.segment_ns.len()), Trigger::Automatic))
            }
        }
    }

    fn open_automatic(&mut self, idx: u64) -> SegmentEvent {
        let oldest = self.frames - self.filled as u64;
        let start = self
            .first_moving
            .saturating_sub(self.config.margin as u64)
            .max(oldest);
        let (w, d) = (self.config.window as u64, self.config.dim);
        self.segment.clear();
        self.segment_ns.clear();
        for j in start..=idx {
            let s = (j % w) as usize;
            self.segment
                .extend_from_slice(&self.ring[s * d..(s + 1) * d]);
            self.segment_ns.push(self.ring_ns[s]);
        }
        self.state = State::InSegment {
            start,
            trigger: Trigger::Automatic,
            moved: true,
        };
        self.still_run = 0;
        SegmentEvent::Started {
            frame: start,
            capture_ns: self.ring_ns[(start % w) as usize],
            trigger: Trigger::Automatic,
        }
    }

    /// Closes the open segment keeping its first `keep` frames.
    fn finish(&mut self, keep: usize, ended_by: Trigger) -> SegmentEvent {
        let State::InSegment { start, trigger, .. } = self.state else {
            // Callers check; an idle segmenter has nothing to close.
            return SegmentEvent::Discarded {
                start_frame: self.frames,
                n_frames: 0,
                reason: DiscardReason::TooShort {
                    min: self.config.min_segment_frames,
                },
            };
        };
        let d = self.config.dim;
        let event = if keep < self.config.min_segment_frames {
            SegmentEvent::Discarded {
                start_frame: start,
                n_frames: keep,
                reason: DiscardReason::TooShort {
                    min: self.config.min_segment_frames,
                },
            }
        } else {
            // Copy out so the buffers keep their capacity for the next demonstration.
            SegmentEvent::Ended(Segment {
                start_frame: start,
                end_frame: start + keep as u64 - 1,
                start_ns: self.segment_ns[0],
                end_ns: self.segment_ns[keep - 1],
                started_by: trigger,
                ended_by,
                dim: d,
                frames: self.segment[..keep * d].to_vec(),
            })
        };
        self.end_without_segment();
        event
    }

    fn end_without_segment(&mut self) {
        self.segment.clear();
        self.segment_ns.clear();
        self.state = State::Idle;
        self.still_run = 0;
        self.moving_run = 0;
    }
}
