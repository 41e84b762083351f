//! The expected sufficient statistics of one Baum-Welch E-step (Σ γ, Σ γ x, Σ γ x xᵀ, Σ ξ),
//! and the vectorised kernels that accumulate them. Filled by inference's E-step, read by
//! training's M-step: its own module, so that neither of the two depends on the other.

/// A state's M-step sums run over the window of frames between the first and the last
/// where its posterior reaches this value (all frames inside the window count). Outside the
/// window every frame weighs less than 1e-14, far below the 1e-9 relative agreement with
/// hmmlearn, and in a left-to-right model the window is a short stretch of the sequence.
const GAMMA_SKIP: f64 = 1e-14;

/// Expected sufficient statistics of one E-step, summed over sequences.
#[derive(Debug, Clone)]
pub(crate) struct Stats {
    pub(crate) diag_only: bool,
    /// Whether to sum the first and second moments (the last E-step of a fit only needs
    /// the occupancies).
    pub(crate) moments: bool,
    pub(crate) post: Vec<f64>,
    pub(crate) obs: Vec<f64>,
    /// Σ γ x xᵀ, lower triangle of a row-major D×D block per state.
    pub(crate) obs2: Vec<f64>,
    pub(crate) trans: Vec<f64>,
    pub(crate) log_likelihood: f64,
    pub(crate) sequences: usize,
    pub(crate) fallbacks: usize,
    /// Scratch for γ ⊙ x_r (D rows of one state's window); not a statistic.
    pub(crate) weighted: Vec<f64>,
}

impl Stats {
    pub(crate) fn new(n: usize, d: usize) -> Self {
        Stats {
            diag_only: false,
            moments: true,
            post: vec![0.0; n],
            obs: vec![0.0; n * d],
            obs2: vec![0.0; n * d * d],
            trans: vec![0.0; n * n],
            log_likelihood: 0.0,
            sequences: 0,
            fallbacks: 0,
            weighted: Vec::new(),
        }
    }

    pub(crate) fn merge(&mut self, o: &Stats) {
        for (a, b) in [
            (&mut self.post, &o.post),
            (&mut self.obs, &o.obs),
            (&mut self.obs2, &o.obs2),
            (&mut self.trans, &o.trans),
        ] {
            a.iter_mut().zip(b.iter()).for_each(|(x, y)| *x += y);
        }
        self.log_likelihood += o.log_likelihood;
        self.sequences += o.sequences;
        self.fallbacks += o.fallbacks;
    }

    pub(crate) fn clear(&mut self) {
        for v in [
            &mut self.post,
            &mut self.obs,
            &mut self.obs2,
            &mut self.trans,
        ] {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        self.log_likelihood = 0.0;
        self.sequences = 0;
        self.fallbacks = 0;
    }

    /// Adds one sequence's posteriors. `gamma` is state-major (N×T), `cols` the sequence
    /// dimension-major (D×T). Each state only sums over the window of frames where its
    /// posterior reaches [`GAMMA_SKIP`] — in a left-to-right model a short stretch of the
    /// sequence — and the sums run over contiguous frames, so they vectorise.
    pub(crate) fn accumulate(&mut self, gamma: &[f64], cols: &[f64], t_len: usize) {
        accumulate(self, gamma, cols, t_len);
    }
}

crate::simd::multiversion!(
    fn accumulate(st: &mut Stats, gamma: &[f64], cols: &[f64], t_len: usize)
        => accumulate_kernel
);

/// [`Stats::accumulate`]. The second moments Σ γ x_r x_c are formed as dot products of
/// γ ⊙ x_r (computed once per r, in `st.weighted`) with x_c: the same products in the same
/// order as γ·x_r·x_c per term, at one multiply instead of two. For D ≤ 12 the dot products
/// of one row r run interleaved ([`dots`]).
#[inline(always)]
fn accumulate_kernel(st: &mut Stats, gamma: &[f64], cols: &[f64], t_len: usize) {
    let d = st.obs.len() / st.post.len();
    let Stats {
        diag_only,
        moments,
        post,
        obs,
        obs2,
        weighted,
        ..
    } = st;
    for (i, g) in gamma.chunks_exact(t_len).enumerate() {
        let Some(lo) = g.iter().position(|&v| v >= GAMMA_SKIP) else {
            continue;
        };
        let hi = t_len - g.iter().rev().position(|&v| v >= GAMMA_SKIP).unwrap_or(0);
        let gw = &g[lo..hi];
        post[i] += gw.iter().sum::<f64>();
        if !*moments {
            continue;
        }
        let w = gw.len();
        let col = |j: usize| &cols[j * t_len + lo..j * t_len + hi];
        if weighted.len() < d * w {
            weighted.resize(d * w, 0.0);
        }
        for (r, gx) in weighted.chunks_exact_mut(w).take(d).enumerate() {
            for ((o, g), x) in gx.iter_mut().zip(gw).zip(col(r)) {
                *o = g * x;
            }
        }
        let obs = &mut obs[i * d..(i + 1) * d];
        let o2 = &mut obs2[i * d * d..(i + 1) * d * d];
        if d <= MAX_INTERLEAVED && !*diag_only {
            let mut xs: [&[f64]; MAX_INTERLEAVED] = [&[]; MAX_INTERLEAVED];
            for (j, x) in xs.iter_mut().take(d).enumerate() {
                *x = col(j);
            }
            for (o, v) in obs.iter_mut().zip(dots(gw, &xs, d)) {
                *o += v;
            }
            for (r, gx) in weighted.chunks_exact(w).take(d).enumerate() {
                for (o, v) in o2[r * d..r * d + r + 1]
                    .iter_mut()
                    .zip(dots(gx, &xs, r + 1))
                {
                    *o += v;
                }
            }
            continue;
        }
        for j in 0..d {
            obs[j] += dot(gw, col(j));
        }
        for (r, gx) in weighted.chunks_exact(w).take(d).enumerate() {
            for c in 0..=r {
                if *diag_only && r != c {
                    continue;
                }
                o2[r * d + c] += dot(gx, col(c));
            }
        }
    }
}

/// Dimensions whose dot products [`dots`] interleaves.
const MAX_INTERLEAVED: usize = 12;

/// Σ a_k b_k with four independent accumulators (vectorises; rounding differs from a
/// sequential sum only in the last bits).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let b = &b[..a.len()];
    let (a4, a_tail) = a.as_chunks::<4>();
    let (b4, b_tail) = b.as_chunks::<4>();
    let mut acc = [0.0f64; 4];
    for (x, y) in a4.iter().zip(b4) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for (x, y) in a_tail.iter().zip(b_tail) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// [`dot`]`(a, xs[c])` for every c < `count` (≤ 12), bit for bit, but with the
/// accumulators of all c advanced together, so that one load of `a` serves every c and the
/// additions of different c overlap instead of waiting on one chain.
#[inline(always)]
fn dots(a: &[f64], xs: &[&[f64]; MAX_INTERLEAVED], count: usize) -> [f64; MAX_INTERLEAVED] {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: the running CPU supports AVX (checked just above).
        return unsafe { dots_avx(a, xs, count) };
    }
    dots_portable(a, xs, count)
}

/// [`dots`] with the four accumulators of each c in one AVX register. Left to itself the
/// compiler vectorises the portable version across c instead (pairs of c per register,
/// with shuffles), which is several times slower. Same operations, same order: the result
/// is bit-identical to [`dots_portable`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn dots_avx(a: &[f64], xs: &[&[f64]; MAX_INTERLEAVED], count: usize) -> [f64; MAX_INTERLEAVED] {
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    };
    let len = a.len();
    let (a4, a_tail) = a.as_chunks::<4>();
    let mut x4: [&[[f64; 4]]; MAX_INTERLEAVED] = [&[]; MAX_INTERLEAVED];
    for (o, x) in x4.iter_mut().zip(xs).take(count) {
        *o = &x[..len].as_chunks::<4>().0[..a4.len()];
    }
    let load = |v: &[f64; 4]| -> __m256d {
        // SAFETY: `v` is four initialised f64; the load is unaligned.
        unsafe { _mm256_loadu_pd(v.as_ptr()) }
    };
    let mut acc = [_mm256_setzero_pd(); MAX_INTERLEAVED];
    for (k, g) in a4.iter().enumerate() {
        let g = load(g);
        crate::simd::unroll12!(C, {
            if C < count {
                acc[C] = _mm256_add_pd(acc[C], _mm256_mul_pd(g, load(&x4[C][k])));
            }
        });
    }
    let mut out = [0.0; MAX_INTERLEAVED];
    crate::simd::unroll12!(C, {
        if C < count {
            let mut tail = 0.0;
            for (x, y) in a_tail.iter().zip(&xs[C][len - a_tail.len()..len]) {
                tail += x * y;
            }
            let mut v = [0.0; 4];
            // SAFETY: `v` has room for four f64.
            unsafe { _mm256_storeu_pd(v.as_mut_ptr(), acc[C]) };
            out[C] = (v[0] + v[1]) + (v[2] + v[3]) + tail;
        }
    });
    out
}

/// [`dots`] for any CPU.
#[inline(always)]
fn dots_portable(
    a: &[f64],
    xs: &[&[f64]; MAX_INTERLEAVED],
    count: usize,
) -> [f64; MAX_INTERLEAVED] {
    let len = a.len();
    let (a4, a_tail) = a.as_chunks::<4>();
    let mut acc = [[0.0f64; 4]; MAX_INTERLEAVED];
    let mut x4: [&[[f64; 4]]; MAX_INTERLEAVED] = [&[]; MAX_INTERLEAVED];
    for (o, x) in x4.iter_mut().zip(xs).take(count) {
        *o = x[..len].as_chunks::<4>().0;
    }
    for (k, g) in a4.iter().enumerate() {
        crate::simd::unroll12!(C, {
            if C < count {
                let x = &x4[C][k];
                for l in 0..4 {
                    acc[C][l] += g[l] * x[l];
                }
            }
        });
    }
    // Constant indices only, here too: one run-time index into `acc` would keep it in
    // memory instead of registers.
    let mut out = [0.0; MAX_INTERLEAVED];
    crate::simd::unroll12!(C, {
        if C < count {
            let mut tail = 0.0;
            for (x, y) in a_tail.iter().zip(&xs[C][len - a_tail.len()..len]) {
                tail += x * y;
            }
            let a = &acc[C];
            out[C] = (a[0] + a[1]) + (a[2] + a[3]) + tail;
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interleaved dot products must equal the single ones bit for bit, for every
    /// count and for lengths with and without a tail.
    #[test]
    fn interleaved_dots_equal_single_dots_bitwise() {
        for len in 0..14usize {
            let a: Vec<f64> = (0..len).map(|k| (k as f64 * 0.37).sin() * 1e-3).collect();
            let cols: Vec<Vec<f64>> = (0..MAX_INTERLEAVED)
                .map(|c| (0..len).map(|k| ((k * 7 + c) as f64).cos() * 3.1).collect())
                .collect();
            let mut xs: [&[f64]; MAX_INTERLEAVED] = [&[]; MAX_INTERLEAVED];
            for (x, c) in xs.iter_mut().zip(&cols) {
                *x = c;
            }
            for count in 1..=MAX_INTERLEAVED {
                let got = dots(&a, &xs, count);
                assert_eq!(got, dots_portable(&a, &xs, count));
                for c in 0..count {
                    assert_eq!(
                        got[c].to_bits(),
                        dot(&a, &cols[c]).to_bits(),
                        "len {len} c {c}"
                    );
                }
            }
        }
    }
}
