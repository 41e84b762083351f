//! Run-time selection of the instruction set for the hot loops.
//!
//! CI and users build for the generic x86-64 target (SSE2 only), so the vector units of
//! newer CPUs are reached by compiling a kernel several times and picking a copy when it
//! is called: [`multiversion!`] wraps an `#[inline(always)]` kernel in an AVX-512F and an
//! AVX copy and a dispatcher that tests the CPU once per call (a cached atomic load).
//!
//! The copies give bit-identical results: the kernels only vectorise across independent
//! lanes (frames, or the fixed accumulators of a sum), Rust never contracts a multiply and
//! an add into an FMA, and LLVM never reorders floating-point operations, so every lane
//! performs the same IEEE operations in the same order on every instruction set.

/// `multiversion!(pub(crate) fn name(a: A, b: B) -> R => kernel);` defines `name`, which
/// calls the `#[inline(always)]` function `kernel` compiled for the best instruction set
/// the running CPU supports.
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $kernel:path) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                fn avx512($($arg: $ty),*) $(-> $ret)? {
                    $kernel($($arg),*)
                }
                #[target_feature(enable = "avx")]
                fn avx($($arg: $ty),*) $(-> $ret)? {
                    $kernel($($arg),*)
                }
                if std::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the running CPU supports AVX-512F (checked just above).
                    return unsafe { avx512($($arg),*) };
                }
                if std::is_x86_feature_detected!("avx") {
                    // SAFETY: the running CPU supports AVX (checked just above).
                    return unsafe { avx($($arg),*) };
                }
            }
            $kernel($($arg),*)
        }
    };
}

pub(crate) use multiversion;

/// Expands `$body` once for every index 0..12, each time with `$i` a `const usize`. With
/// D a const generic, `if $i < D` folds away at compile time and the loop becomes
/// straight-line code with every per-index accumulator in a register (LLVM's own unroller
/// stops short of a 45-step triangle). With a run-time bound the tests stay, but they are
/// perfectly predicted and the accumulators still get registers.
macro_rules! unroll12 {
    ($i:ident, $body:block) => {{
        $crate::simd::unroll12!(@ $i, $body, 0 1 2 3 4 5 6 7 8 9 10 11)
    }};
    (@ $i:ident, $body:block, $($v:literal)*) => {{
        $({
            #[allow(non_upper_case_globals)]
            const $i: usize = $v;
            $body
        })*
    }};
}

pub(crate) use unroll12;

/// e^x for x ≤ 0 (0 below −745.2, where e^x rounds to zero), within 2 ulp of the correctly
/// rounded value, written without branches or calls so that a loop over lanes vectorises.
///
/// The scaled E-step exponentiates every shifted emission (N per frame); the libm call
/// cannot be vectorised and was a sixth of the training time. Method: x = n ln 2 + r with
/// n = round(x / ln 2) (by the 1.5·2⁵² shifter, which also leaves n in the low bits),
/// |r| ≤ ln 2 / 2 with ln 2 split in two so that n·ln2_hi is exact, e^r by its Taylor series
/// to degree 13 (truncation < 5e-18), then · 2ⁿ as two exact-or-once-rounded power-of-two
/// factors, so that results in the subnormal range are rounded once.
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f64) -> f64 {
    const SHIFTER: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // 1/k! for k = 13 down to 2.
    const C: [f64; 12] = [
        1.0 / 6_227_020_800.0,
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
    ];
    let xc = x.max(-746.0);
    let t = xc * std::f64::consts::LOG2_E + SHIFTER;
    let nf = t - SHIFTER;
    let n = (t.to_bits() as i64).wrapping_sub(SHIFTER.to_bits() as i64);
    let r = (xc - nf * LN2_HI) - nf * LN2_LO;
    let mut p = C[0];
    for c in &C[1..] {
        p = p * r + c;
    }
    let p = (p * r + 1.0) * r + 1.0;
    let n1 = n >> 1;
    let n2 = n - n1;
    let s1 = f64::from_bits(((n1 + 1023) as u64) << 52);
    let s2 = f64::from_bits(((n2 + 1023) as u64) << 52);
    let y = p * s1 * s2;
    if x < -745.2 { 0.0 } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_nonpositive_is_within_two_ulp_of_libm() {
        let mut worst_ulp = 0.0f64;
        for i in 0..200_000 {
            let x = -(i as f64) * 745.3 / 200_000.0 - (i % 7) as f64 * 1e-9;
            let want = x.exp();
            let got = exp_nonpositive(x);
            if want == 0.0 {
                assert!(got <= f64::from_bits(1), "x {x}: {got} for 0");
                continue;
            }
            // ulp of the result, including in the subnormal range.
            let ulp = (f64::from_bits(want.to_bits() + 1) - want).max(f64::from_bits(1));
            worst_ulp = worst_ulp.max((got - want).abs() / ulp);
        }
        assert!(worst_ulp <= 2.0, "worst error {worst_ulp} ulp");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-800.0), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
    }
}
