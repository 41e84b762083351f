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
