//! Shared test harness: a bus with a prefix of its own that cleans up after itself.

#![allow(dead_code, unreachable_pub)] // each test binary uses a different part of the harness

use pipeline::{Bus, BusConfig, WaitMode};

/// A bus under a unique prefix; on drop it removes the prefix's last /dev/shm file.
/// Declare it before any node so that it drops after them.
pub struct TestBus(pub Bus);

impl TestBus {
    pub fn new(stem: &str) -> Self {
        Self::with(BusConfig::new(BusConfig::unique_prefix(stem)))
    }

    pub fn with(config: BusConfig) -> Self {
        Self(Bus::new(config).expect("bus"))
    }

    pub fn mode(stem: &str, mode: WaitMode) -> Self {
        Self::with(BusConfig::new(BusConfig::unique_prefix(stem)).wait_mode(mode))
    }
}

impl std::ops::Deref for TestBus {
    type Target = Bus;
    fn deref(&self) -> &Bus {
        &self.0
    }
}

impl Drop for TestBus {
    fn drop(&mut self) {
        let _ = self.0.retire();
    }
}

/// A frame whose contents depend on `seq`, with awkward floats (NaN payload, -0.0, subnormal).
pub fn frame(source_id: u32, seq: u64) -> pipeline::MocapFrame {
    use pipeline::{ObjectPose, Origin};
    let mut f = pipeline::MocapFrame::robot_joints(
        pipeline::Header::new(source_id, seq, 1_000_000_000 + seq * 8_333_333),
        [
            seq as f64,
            -0.0,
            5e-324,
            f64::from_bits(0x7ff8_0000_0000_beef),
            1.0,
            2.0,
            3.0,
            4.0,
            5.0,
        ],
    );
    f.push_object(ObjectPose::new(0, Origin::Mocap, [seq as f64 * 0.01; 9]));
    f
}
