//! The learner's merge of its input streams, as pure types: the one place where the
//! teacher's and the robot's streams meet, and so the one place that decides the order in
//! which inputs reach the learner (see the crate's "Data flow and determinism").
//!
//! * [`Merge`] keys every input by (capture time, [`Rank`], source, sequence) and releases it
//!   only once the watermark of both streams has passed its capture time. The teacher's
//!   watermark is the newest teacher frame seen (its keys are sent before the frame of the
//!   same tick, so they are queued by then); the robot's is the newest world state, and
//!   starts at the first teacher frame (the robot's tick 0 is its initial world).
//! * [`Join`] pairs a mocap frame with its retargeted pose by (source, sequence): the learner
//!   needs both (the pose's joints, the frame's object), and they arrive on two topics.
//!
//! No clock, no transport: the node feeds them what it drains from its subscribers, and the
//! unit tests below feed them by hand.

use std::collections::BTreeMap;

/// Rank of an input among inputs of equal capture time: the robot's reset before its
/// observation, the teacher's keys before its frame (a key pressed "at" a frame applies to
/// it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum Rank {
    /// An event of the robot (the box was reset).
    RobotEvent = 0,
    /// A world state of the robot.
    RobotWorld = 1,
    /// A key of the teacher.
    TeacherEvent = 2,
    /// A frame of the teacher.
    TeacherFrame = 3,
}

/// Where an input sits in the total order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct MergeKey {
    /// Capture time, ns.
    pub(crate) time_ns: u64,
    /// Rank among equal times.
    pub(crate) rank: Rank,
    /// The sender's source id.
    pub(crate) source: u32,
    /// The sender's sequence number on its topic.
    pub(crate) sequence: u64,
}

/// The watermark merge of the teacher's and the robot's inputs.
#[derive(Debug, Clone)]
pub(crate) struct Merge<T> {
    queue: BTreeMap<MergeKey, T>,
    /// Capture time of the first teacher frame: tick 0.
    t0: Option<u64>,
    teacher_mark: Option<u64>,
    robot_mark: u64,
}

impl<T> Default for Merge<T> {
    fn default() -> Self {
        Self {
            queue: BTreeMap::new(),
            t0: None,
            teacher_mark: None,
            robot_mark: 0,
        }
    }
}

impl<T> Merge<T> {
    /// A teacher frame: queued, and the teacher's watermark moves to its time.
    pub(crate) fn teacher_frame(&mut self, time_ns: u64, source: u32, sequence: u64, item: T) {
        self.insert(time_ns, Rank::TeacherFrame, source, sequence, item);
        self.teacher_mark = Some(self.teacher_mark.map_or(time_ns, |m| m.max(time_ns)));
        if self.t0.is_none() {
            self.t0 = Some(time_ns);
            self.robot_mark = self.robot_mark.max(time_ns);
        }
    }

    /// A robot world state (`item` is `None` when it carries nothing to learn from): the
    /// robot's watermark moves to its time either way.
    pub(crate) fn robot_world(
        &mut self,
        time_ns: u64,
        source: u32,
        sequence: u64,
        item: Option<T>,
    ) {
        if let Some(item) = item {
            self.insert(time_ns, Rank::RobotWorld, source, sequence, item);
        }
        self.robot_mark = self.robot_mark.max(time_ns);
    }

    /// An event of the teacher or the robot. It does not move a watermark: its sender's next
    /// frame or world state does.
    pub(crate) fn event(&mut self, time_ns: u64, robot: bool, source: u32, sequence: u64, item: T) {
        let rank = if robot {
            Rank::RobotEvent
        } else {
            Rank::TeacherEvent
        };
        self.insert(time_ns, rank, source, sequence, item);
    }

    fn insert(&mut self, time_ns: u64, rank: Rank, source: u32, sequence: u64, item: T) {
        let key = MergeKey {
            time_ns,
            rank,
            source,
            sequence,
        };
        self.queue.insert(key, item);
    }

    /// Capture time of tick 0, once the first teacher frame was seen.
    pub(crate) fn t0(&self) -> Option<u64> {
        self.t0
    }

    /// The teacher's watermark: the newest teacher frame's time.
    pub(crate) fn teacher_mark(&self) -> Option<u64> {
        self.teacher_mark
    }

    /// Inputs at or before this time may be applied: both watermarks have passed it. `None`
    /// before the first teacher frame.
    pub(crate) fn bound(&self) -> Option<u64> {
        self.teacher_mark.map(|t| t.min(self.robot_mark))
    }

    /// The next input in order, if both watermarks have passed it.
    pub(crate) fn pop(&mut self) -> Option<(MergeKey, T)> {
        let bound = self.bound()?;
        let entry = self.queue.first_entry()?;
        if entry.key().time_ns > bound {
            return None;
        }
        Some(entry.remove_entry())
    }

    /// The capture time of the first queued input for which `f` holds (`u64::MAX` if none).
    pub(crate) fn first_time(&self, mut f: impl FnMut(&T) -> bool) -> u64 {
        self.queue
            .iter()
            .find(|(_, item)| f(item))
            .map_or(u64::MAX, |(key, _)| key.time_ns)
    }

    /// Inputs waiting.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.queue.len()
    }
}

/// Pairs the samples of two topics that describe the same frame, by key, in key order.
#[derive(Debug, Clone)]
pub(crate) struct Join<K, A, B> {
    left: BTreeMap<K, A>,
    right: BTreeMap<K, B>,
}

impl<K: Ord + Copy, A, B> Default for Join<K, A, B> {
    fn default() -> Self {
        Self {
            left: BTreeMap::new(),
            right: BTreeMap::new(),
        }
    }
}

impl<K: Ord + Copy, A, B> Join<K, A, B> {
    /// A sample of the first topic.
    pub(crate) fn left(&mut self, key: K, a: A) {
        self.left.insert(key, a);
    }

    /// A sample of the second topic.
    pub(crate) fn right(&mut self, key: K, b: B) {
        self.right.insert(key, b);
    }

    /// The next pair, in key order. The second topic's samples are taken in order: one
    /// waits until its first-topic sample arrives; first-topic samples older than a pair
    /// never get a partner (theirs was lost on the way) and are dropped.
    pub(crate) fn pop(&mut self) -> Option<(K, A, B)> {
        let entry = self.right.first_entry()?;
        let key = *entry.key();
        let a = self.left.remove(&key)?;
        let b = entry.remove();
        self.left.retain(|k, _| *k > key);
        Some((key, a, b))
    }

    /// First-topic samples waiting for their partner.
    #[cfg(test)]
    pub(crate) fn waiting_left(&self) -> usize {
        self.left.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TICK: u64 = 8_333_333;

    fn drain<T>(m: &mut Merge<T>) -> Vec<T> {
        std::iter::from_fn(|| m.pop().map(|(_, t)| t)).collect()
    }

    #[test]
    fn nothing_is_released_before_the_first_teacher_frame() {
        let mut m = Merge::default();
        m.robot_world(0, 4, 0, Some("world 0"));
        m.event(0, true, 4, 0, "reset");
        assert_eq!(m.bound(), None);
        assert!(m.pop().is_none());
        m.teacher_frame(0, 1, 0, "frame 0");
        assert_eq!((m.t0(), m.bound()), (Some(0), Some(0)));
        assert_eq!(drain(&mut m), vec!["reset", "world 0", "frame 0"]);
    }

    #[test]
    fn equal_times_go_robot_event_world_teacher_key_frame() {
        let mut m = Merge::default();
        m.teacher_frame(TICK, 1, 1, "teacher frame");
        m.event(TICK, false, 1, 7, "teacher key");
        m.robot_world(TICK, 4, 1, Some("robot world"));
        m.event(TICK, true, 4, 3, "robot reset");
        assert_eq!(
            drain(&mut m),
            vec!["robot reset", "robot world", "teacher key", "teacher frame"]
        );
    }

    #[test]
    fn an_input_waits_until_both_watermarks_have_passed_it() {
        let mut m = Merge::default();
        // Tick 0 of both, then the teacher runs three ticks ahead of the robot.
        m.teacher_frame(0, 1, 0, "t0");
        for k in 1..=3 {
            m.teacher_frame(k * TICK, 1, k, "t");
        }
        assert_eq!(m.bound(), Some(0), "the robot's watermark starts at tick 0");
        assert_eq!(drain(&mut m), vec!["t0"]);
        assert_eq!(m.len(), 3);
        // A world state without an object moves the robot's watermark all the same.
        m.robot_world(2 * TICK, 4, 2, None);
        assert_eq!(m.bound(), Some(2 * TICK));
        assert_eq!(drain(&mut m).len(), 2);
        // An event does not move a watermark: the key at tick 5 waits for tick 5's frame.
        m.robot_world(9 * TICK, 4, 9, None);
        m.event(5 * TICK, false, 1, 0, "key");
        assert_eq!(m.bound(), Some(3 * TICK));
        assert_eq!(drain(&mut m), vec!["t"]);
        assert!(m.pop().is_none());
        m.teacher_frame(5 * TICK, 1, 5, "t5");
        assert_eq!(drain(&mut m), vec!["key", "t5"]);
        assert_eq!(m.teacher_mark(), Some(5 * TICK));
    }

    #[test]
    fn the_order_does_not_depend_on_the_order_of_arrival() {
        // Three ticks of both streams, with a key and a reset, pushed in every rotation of
        // arrival order: the same inputs come out in the same order.
        type Push = fn(&mut Merge<u32>);
        let pushes: [Push; 8] = [
            |m| m.teacher_frame(0, 1, 0, 0),
            |m| m.teacher_frame(TICK, 1, 1, 1),
            |m| m.event(TICK, false, 1, 0, 2),
            |m| m.teacher_frame(2 * TICK, 1, 2, 3),
            |m| m.robot_world(TICK, 4, 1, Some(4)),
            |m| m.event(2 * TICK, true, 4, 0, 5),
            |m| m.robot_world(2 * TICK, 4, 2, Some(6)),
            |m| m.robot_world(3 * TICK, 4, 3, None),
        ];
        let mut orders = Vec::new();
        for r in 0..pushes.len() {
            let mut m = Merge::default();
            for p in pushes.iter().cycle().skip(r).take(pushes.len()) {
                p(&mut m);
            }
            orders.push(drain(&mut m));
        }
        assert_eq!(orders[0], vec![0, 4, 2, 1, 5, 6, 3]);
        assert!(orders.iter().all(|o| *o == orders[0]), "{orders:?}");
    }

    #[test]
    fn first_time_finds_the_first_matching_input() {
        let mut m = Merge::default();
        m.teacher_frame(0, 1, 0, 'f');
        m.event(3 * TICK, false, 1, 0, 'k');
        m.event(5 * TICK, false, 1, 1, 'k');
        assert_eq!(m.first_time(|c| *c == 'k'), 3 * TICK);
        assert_eq!(m.first_time(|c| *c == 'x'), u64::MAX);
    }

    #[test]
    fn join_pairs_by_key_and_drops_what_lost_its_partner() {
        let mut j: Join<(u32, u64), &str, &str> = Join::default();
        j.left((1, 0), "frame 0");
        j.left((1, 1), "frame 1");
        j.left((1, 2), "frame 2");
        // The pose of frame 1 arrives first, then frame 0's never does.
        j.right((1, 1), "pose 1");
        assert_eq!(j.pop(), Some(((1, 1), "frame 1", "pose 1")));
        assert_eq!(j.waiting_left(), 1, "frame 0 lost its pose: dropped");
        // A pose whose frame is not here yet waits for it.
        j.right((1, 3), "pose 3");
        j.right((1, 2), "pose 2");
        assert_eq!(j.pop(), Some(((1, 2), "frame 2", "pose 2")));
        assert_eq!(j.pop(), None);
        j.left((1, 3), "frame 3");
        assert_eq!(j.pop(), Some(((1, 3), "frame 3", "pose 3")));
        assert_eq!(j.waiting_left(), 0);
    }
}
