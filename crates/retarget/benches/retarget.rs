//! Criterion benches of the retargeting hot paths: parsing a CMU clip (MB/s) and
//! retargeting one 120 Hz frame (target < 5 µs). Each figure is also printed as a fraction
//! of the 8.33 ms frame budget (DESIGN.md).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use retarget::{Bvh, MappingConfig, Retargeter, TeacherFrame};

const CLIP: &[u8] = include_bytes!("../../../assets/mocap/115_02.bvh");
const FRAME_BUDGET: Duration = Duration::from_nanos(8_333_333);

/// Mean wall time of `f` over `iters` runs, printed against the frame budget. Benchmarks
/// are one of the few places allowed to read the wall clock (clippy.toml).
#[allow(clippy::disallowed_methods)] // reason: a benchmark measures wall time
fn report_budget(name: &str, iters: u32, mut f: impl FnMut()) {
    f();
    let start = std::time::Instant::now();
    for _ in 0..iters {
        f();
    }
    let mean = start.elapsed() / iters;
    println!(
        "{name}: {:.3} µs per call = {:.4} % of the 8.33 ms frame budget",
        mean.as_secs_f64() * 1e6,
        100.0 * mean.as_secs_f64() / FRAME_BUDGET.as_secs_f64()
    );
}

fn parse(c: &mut Criterion) {
    let mut g = c.benchmark_group("bvh_parse");
    g.throughput(Throughput::Bytes(CLIP.len() as u64));
    g.bench_function("cmu_115_02", |b| {
        b.iter(|| Bvh::parse(black_box(CLIP)).map(|x| x.num_frames()))
    });
    g.finish();
    report_budget("bvh_parse/cmu_115_02 (305 kB, 401 frames)", 50, || {
        black_box(Bvh::parse(black_box(CLIP)).map(|x| x.num_frames()).ok());
    });
}

fn retarget_frame(c: &mut Criterion) {
    let Ok(bvh) = Bvh::parse(CLIP) else {
        eprintln!("shipped clip does not parse");
        return;
    };
    let Ok(config) = MappingConfig::cmu_cgspeed() else {
        eprintln!("shipped mapping does not parse");
        return;
    };
    // Wide limits: the bench measures the arithmetic, whatever the robot's limits are.
    let Ok(limits) = vocabulary::JointLimits::new([-3.0; 9], [3.0; 9]) else {
        return;
    };
    let Ok(mut r) = Retargeter::for_skeleton(bvh.skeleton(), &config, limits) else {
        eprintln!("mapping does not fit the clip");
        return;
    };
    let frames: Vec<&[f64]> = bvh.frames().collect();
    let mut i = 0usize;
    let mut step = move || {
        i = (i + 1) % frames.len();
        r.step(TeacherFrame::Skeleton(black_box(frames[i])))
            .map(|p| p.q[0])
    };
    c.bench_function("retarget_one_frame/cmu_skeleton", |b| b.iter(&mut step));
    report_budget("retarget_one_frame/cmu_skeleton", 100_000, || {
        black_box(step().ok());
    });

    let mut joint = Retargeter::joint_space(retarget::LinearMap::identity(), limits);
    let q = [0.1, 1.2, 0.2, -0.3, -0.8, 1.1, -0.2, 0.3, -0.7];
    c.bench_function("retarget_one_frame/joint_space", |b| {
        b.iter(|| {
            joint
                .step(TeacherFrame::Joints(black_box(&q)))
                .map(|p| p.q[0])
        })
    });
}

criterion_group!(benches, parse, retarget_frame);
criterion_main!(benches);
