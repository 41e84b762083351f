//! Run-time selection of the instruction set for the hot loops.
//!
//! CI and users build for the generic x86-64 target (SSE2 only), so the vector units of
//! newer CPUs are reached by compiling a kernel several times and picking a copy when it
//! is called: [`multiversion!`] wraps an `#[inline(always)]` kernel in an AVX-512F, an
//! AVX2 + FMA and an AVX copy and a dispatcher that tests the CPU once per call (a cached
//! atomic load); other targets (aarch64 robot computers) run the portable kernel.
//!
//! AVX2 matters on CPUs without AVX-512 (AMD before Zen 4, most laptops): plain AVX has
//! 256-bit floating point but only 128-bit integer lanes, and the branch-free `exp` and
//! `ln` below build their powers of two with 64-bit integer arithmetic on the bit patterns,
//! which AVX2 does in full-width registers.
//!
//! The copies give bit-identical results: the kernels only vectorise across independent
//! lanes (frames, or the fixed accumulators of a sum), Rust never contracts a multiply and
//! an add into an FMA (enabling the FMA feature only lets code that asks for `mul_add` use
//! it, and these kernels do not), and LLVM never reorders floating-point operations, so
//! every lane performs the same IEEE operations in the same order on every instruction set.
//! Tests run every copy the machine has and compare the bits ([`forced`]).

/// An instruction-set copy of a [`multiversion!`] kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The kernel as compiled for the build's target (SSE2 on generic x86-64).
    Portable,
    /// AVX (Sandy Bridge and later).
    Avx,
    /// AVX2 and FMA (Haswell, Zen and later).
    Avx2Fma,
    /// AVX-512F (Skylake-SP, Zen 4 and later).
    Avx512,
}

impl Isa {
    /// Every copy this CPU can run, best last.
    #[cfg(test)]
    pub(crate) fn available() -> Vec<Isa> {
        let mut v = vec![Isa::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx") {
                v.push(Isa::Avx);
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                v.push(Isa::Avx2Fma);
            }
            if std::is_x86_feature_detected!("avx512f") {
                v.push(Isa::Avx512);
            }
        }
        v
    }
}

#[cfg(test)]
thread_local! {
    static FORCED: std::cell::Cell<Option<Isa>> = const { std::cell::Cell::new(None) };
}

/// Test builds: runs `f` with every [`multiversion!`] kernel on this thread using copy
/// `isa` (which the CPU must support, see [`Isa::available`]).
#[cfg(test)]
pub(crate) fn forced<R>(isa: Isa, f: impl FnOnce() -> R) -> R {
    let before = FORCED.with(|c| c.replace(Some(isa)));
    let r = f();
    FORCED.with(|c| c.set(before));
    r
}

/// The copy a [`multiversion!`] dispatcher should call: the best the CPU has, or in test
/// builds the one [`forced`] names.
#[inline]
pub(crate) fn selected() -> Isa {
    #[cfg(test)]
    if let Some(isa) = FORCED.with(std::cell::Cell::get) {
        return isa;
    }
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            return Isa::Avx512;
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return Isa::Avx2Fma;
        }
        if std::is_x86_feature_detected!("avx") {
            return Isa::Avx;
        }
    }
    Isa::Portable
}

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
                #[target_feature(enable = "avx2,fma")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    $kernel($($arg),*)
                }
                #[target_feature(enable = "avx")]
                fn avx($($arg: $ty),*) $(-> $ret)? {
                    $kernel($($arg),*)
                }
                match $crate::simd::selected() {
                    // SAFETY: `selected` names a copy only if the running CPU supports it
                    // (in tests, `forced` requires the same).
                    $crate::simd::Isa::Avx512 => return unsafe { avx512($($arg),*) },
                    // SAFETY: as above (AVX2 and FMA detected).
                    $crate::simd::Isa::Avx2Fma => return unsafe { avx2($($arg),*) },
                    // SAFETY: as above (AVX detected).
                    $crate::simd::Isa::Avx => return unsafe { avx($($arg),*) },
                    $crate::simd::Isa::Portable => {}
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
    let y = exp_reduced(x.max(-746.0));
    if x < -745.2 { 0.0 } else { y }
}

/// e^x for x ≤ 0 as [`exp_nonpositive`], but 0 wherever e^x is below the smallest normal
/// number (x < −708.39).
///
/// For sums that contain a term of 1 (a log-sum-exp shifted by its maximum) the flushed
/// terms change nothing: each is below 1e-308 of the sum. They matter for speed: on x86 a
/// multiplication with a subnormal operand or result takes a microcode assist of ~100
/// cycles, and in the online recogniser most states' shifted masses are far below e^−708
/// (9-D full covariances), which made those assists three quarters of its time.
#[inline(always)]
pub(crate) fn exp_flushed(x: f64) -> f64 {
    const LIMIT: f64 = -708.39; // e^LIMIT = 1.0007 · f64::MIN_POSITIVE
    let y = exp_reduced(x.max(LIMIT));
    if x < LIMIT { 0.0 } else { y }
}

/// e^x for −746 ≤ x ≤ 0: the shared body of [`exp_nonpositive`] and [`exp_flushed`].
#[inline(always)]
fn exp_reduced(xc: f64) -> f64 {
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
    let t = xc * std::f64::consts::LOG2_E + SHIFTER;
    let nf = t - SHIFTER;
    let n = (t.to_bits() as i64).wrapping_sub(SHIFTER.to_bits() as i64);
    let r = (xc - nf * LN2_HI) - nf * LN2_LO;
    let mut p = C[0];
    for c in &C[1..] {
        p = p * r + c;
    }
    let p = (p * r + 1.0) * r + 1.0;
    // Wrapping integer arithmetic (n is within −1077..=0, nothing wraps): under the test
    // profile's overflow checks, checked `-` and `+` put a branch in every lane and kept the
    // callers' lane loops scalar (the emission pass was a quarter of a test build's push run).
    let n1 = n >> 1;
    let n2 = n.wrapping_sub(n1);
    let s1 = f64::from_bits((n1.wrapping_add(1023) as u64) << 52);
    let s2 = f64::from_bits((n2.wrapping_add(1023) as u64) << 52);
    p * s1 * s2
}

/// ln x for a positive normal x (2.2e-308 ≤ x < ∞), within 1 ulp of the correctly rounded
/// value, written without branches or calls so that a loop over lanes vectorises. Zero,
/// subnormals, negatives, infinities and NaN give meaningless results: callers select
/// those lanes away.
///
/// The online recogniser takes one logarithm per state and frame; the libm call cannot be
/// vectorised and was a third of its time. Method (fdlibm's `e_log.c`): x = 2ᵏ·m with
/// m ∈ [√2/2, √2) (moving the exponent boundary to √2 by an integer add on the bit
/// pattern), f = m − 1, s = f/(2 + f), ln m = f − f²/2 + s(f²/2 + R(s²)) with fdlibm's
/// degree-14 minimax R (error below 2⁻⁵⁸·⁴⁵), plus k·ln 2 in two parts so that k·ln2_hi is
/// exact. k becomes a float through the 2⁵² shifter, which needs no int-to-float
/// instruction that older vector units lack.
#[inline(always)]
pub(crate) fn ln_normal(x: f64) -> f64 {
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
    const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
    const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
    const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
    const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
    const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
    const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);
    /// High word of √2/2's bit pattern: mantissas at or above it move to the next binade.
    const SQRT_HALF_HI: u64 = 0x3fe6_a09e;
    const SHIFTER: f64 = 4_503_599_627_370_496.0; // 2⁵²
    let bits = x.to_bits();
    let ix = bits.wrapping_add((0x3ff0_0000 - SQRT_HALF_HI) << 32);
    let biased = ix >> 52;
    let dk = (f64::from_bits(SHIFTER.to_bits() | biased) - SHIFTER) - 1023.0;
    // Wrapping (nothing wraps): an overflow-checked add would keep lane loops scalar in the
    // test profile, as for `exp_reduced`.
    let m = f64::from_bits((ix & 0x000f_ffff_ffff_ffff).wrapping_add(SQRT_HALF_HI << 32));
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    s * (hfsq + r) + dk * LN2_LO - hfsq + f + dk * LN2_HI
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

    #[test]
    fn exp_flushed_equals_exp_nonpositive_in_the_normal_range_and_zero_below() {
        for i in 0..200_000 {
            let x = -(i as f64) * 745.3 / 200_000.0;
            let (full, flushed) = (exp_nonpositive(x), exp_flushed(x));
            if x >= -708.39 {
                assert_eq!(flushed.to_bits(), full.to_bits(), "x {x}");
            } else {
                assert_eq!(flushed, 0.0, "x {x}");
            }
            assert!(
                flushed == 0.0 || flushed >= f64::MIN_POSITIVE,
                "x {x}: {flushed}"
            );
        }
        assert_eq!(exp_flushed(0.0), 1.0);
        assert_eq!(exp_flushed(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn ln_normal_is_within_one_ulp_of_libm() {
        let ulp_err = |x: f64| {
            let want = x.ln();
            let got = ln_normal(x);
            if want == 0.0 {
                return if got == 0.0 { 0.0 } else { f64::INFINITY };
            }
            let ulp = f64::from_bits(want.abs().to_bits() + 1) - want.abs();
            (got - want).abs() / ulp
        };
        let mut worst = 0.0f64;
        // Every binade from the smallest normal to 2^1023, 2 000 mantissas each, plus the
        // neighbourhoods of 1 and of √2/2 (the reduction's boundary).
        for e in -1022..=1023 {
            for i in 0..2_000u64 {
                let frac = (i * 2_251_799_813_685 + i * 7) & 0x000f_ffff_ffff_ffff;
                let m = f64::from_bits(0x3ff0_0000_0000_0000 | frac);
                let x = m * 2f64.powi(e);
                worst = worst.max(ulp_err(x));
            }
        }
        for i in 0..100_000u64 {
            let one = f64::from_bits(1f64.to_bits() - 50_000 + i);
            let edge = f64::from_bits(std::f64::consts::FRAC_1_SQRT_2.to_bits() - 50_000 + i);
            worst = worst.max(ulp_err(one)).max(ulp_err(edge));
        }
        assert!(worst <= 1.0, "worst error {worst} ulp");
        assert_eq!(ln_normal(1.0), 0.0);
        assert_eq!(ln_normal(f64::MIN_POSITIVE), f64::MIN_POSITIVE.ln());
    }
}
