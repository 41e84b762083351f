//! Synthetic teacher, box and robot for the scenario tests: two gesture types (a one-hand and
//! a two-hand lift, §IV-B), box states in O_h / O_r, and a session harness with an injected
//! 120 Hz clock.
#![allow(dead_code, unreachable_pub)] // each test binary uses a different part of the harness

use imitation::{
    Config, Event, Input, Learner, Mode, Output, RobotObservation, SegmentClosed, State,
    TeacherFrame,
};

pub const FRAME_NS: u64 = 8_333_333;

/// A deterministic noise source (xorshift64*), so every run sees the same "mocap noise".
#[derive(Clone)]
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [−1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        bits as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Hanging arms (DESIGN.md): shoulder pitch +90°, roll ±10°, elbow −25°.
pub const REST: [f64; 9] = [
    0.0,
    std::f64::consts::FRAC_PI_2,
    0.1745,
    0.0,
    -0.4363,
    std::f64::consts::FRAC_PI_2,
    -0.1745,
    0.0,
    -0.4363,
];

/// The two gesture types of §IV-B.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gesture {
    OneHand,
    TwoHands,
}

/// Joint frames of one demonstration: rest → reach and lift → hold, `len` frames, with noise.
pub fn gesture(kind: Gesture, len: usize, noise: &mut Noise, amplitude: f64) -> Vec<[f64; 9]> {
    (0..len)
        .map(|t| {
            let x = t as f64 / (len - 1) as f64;
            // Smooth 0 → 1 → 0.8 profile: reach, lift, settle.
            let s = (std::f64::consts::PI * x).sin() * 0.2 + x;
            let mut q = REST;
            q[0] = 0.25 * s; // waist leans in
            q[1] = REST[1] - 1.2 * s; // left shoulder pitch up
            q[4] = REST[4] - 0.8 * s; // left elbow flexes
            if kind == Gesture::TwoHands {
                q[5] = REST[5] - 1.2 * s;
                q[8] = REST[8] - 0.8 * s;
                q[6] = REST[6] - 0.3 * s; // right arm squeezes inwards
                q[2] = REST[2] + 0.3 * s;
            } else {
                q[3] = 0.6 * s; // the free hand twists under the box
            }
            for v in &mut q {
                *v += amplitude * noise.next();
            }
            q
        })
        .collect()
}

/// The box on the table: [X, Y, Z, θx, θy, θz, σx, σy, σz], normalised (O_h and O_r alike).
pub fn on_table(dx: f64) -> State {
    [0.30 + dx, 0.0, 0.06, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
}

/// The box held at chest height.
pub fn held(d: f64) -> State {
    [0.30 + d, -d, 0.35 + d, 0.0, 0.05, 0.0, 1.0, 1.0, 1.0]
}

/// Small and fast HMM settings for tests that are not about the HMMs.
pub fn config_builder() -> imitation::ConfigBuilder {
    let hmm = hmm::HmmConfig::builder()
        .n_states(6)
        .max_iterations(10)
        .build()
        .expect("valid HMM settings");
    let db = hmm::GestureDbConfig::builder()
        .hmm(hmm)
        .build()
        .expect("valid gesture DB settings");
    Config::builder().gesture_db(db)
}

/// A learner driven by an injected 120 Hz clock, recording every output.
pub struct Session {
    pub learner: Learner,
    pub now: u64,
    pub outputs: Vec<Output>,
}

impl Session {
    pub fn new(config: Config) -> Self {
        Self::from_learner(Learner::with_config(config).expect("valid config"))
    }

    pub fn from_learner(learner: Learner) -> Self {
        Self {
            learner,
            now: 1_000_000_000,
            outputs: Vec::new(),
        }
    }

    pub fn input(&mut self, input: Input) -> Vec<Output> {
        self.now += FRAME_NS;
        let out = self.learner.step(input, self.now).expect("valid input");
        self.outputs.extend(out.iter().cloned());
        out
    }

    pub fn event(&mut self, e: Event) -> Vec<Output> {
        self.input(Input::Event(e))
    }

    pub fn mode(&mut self, m: Mode) -> Vec<Output> {
        self.event(Event::SetMode(m))
    }

    pub fn frame(&mut self, joints: [f64; 9], object: Option<State>) -> Vec<Output> {
        let capture_ns = self.now + FRAME_NS;
        self.input(Input::TeacherFrame(TeacherFrame {
            capture_ns,
            joints,
            object,
        }))
    }

    pub fn robot(&mut self, object: State) -> Vec<Output> {
        let capture_ns = self.now + FRAME_NS;
        self.input(Input::RobotObservation(RobotObservation {
            capture_ns,
            object,
        }))
    }

    /// Rest frames with the box where it is.
    pub fn rest(&mut self, frames: usize, object: State, noise: &mut Noise) {
        for _ in 0..frames {
            let mut q = REST;
            for v in &mut q {
                *v += 0.002 * noise.next();
            }
            self.frame(q, Some(object));
        }
    }

    /// One manually segmented demonstration (§II-A keys) moving the box from `from` to `to`.
    /// Returns the SegmentClosed it produced.
    pub fn demonstrate(
        &mut self,
        kind: Gesture,
        len: usize,
        from: State,
        to: State,
        noise: &mut Noise,
    ) -> SegmentClosed {
        self.event(Event::SegmentStart);
        let frames = gesture(kind, len, noise, 0.01);
        let n = frames.len();
        let mut closed = None;
        for (i, q) in frames.into_iter().enumerate() {
            // The box leaves the table halfway through the motion.
            let object = if i < n / 2 { from } else { to };
            self.frame(q, Some(object));
        }
        for o in self.event(Event::SegmentEnd) {
            if let Output::SegmentClosed(c) = o {
                closed = Some(c);
            }
        }
        closed.expect("the demonstration was learned")
    }

    /// One imitation attempt from `start`: returns (chosen action, result outputs). `outcome`
    /// maps the chosen action to the observed end state.
    pub fn attempt(
        &mut self,
        start: State,
        outcome: impl FnOnce(vocabulary::ActionId) -> State,
    ) -> (Option<imitation::bayes_selector::Decision>, Vec<Output>) {
        let out = self.robot(start);
        let decision = out.iter().find_map(|o| match o {
            Output::Decision(d) => Some(d.clone()),
            _ => None,
        });
        let Some(d) = &decision else {
            return (None, out);
        };
        assert!(
            out.iter()
                .any(|o| matches!(o, Output::PlayRequest { action, .. } if *action == d.action)),
            "a decision comes with its play request"
        );
        self.event(Event::PlaybackFinished);
        let end = outcome(d.action);
        let result = self.robot(end);
        self.event(Event::BoxReset);
        (decision, result)
    }
}

pub fn attempt_result(out: &[Output]) -> Option<imitation::AttemptResult> {
    out.iter().find_map(|o| match o {
        Output::AttemptResult(r) => Some(*r),
        _ => None,
    })
}
