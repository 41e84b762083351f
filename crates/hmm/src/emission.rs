//! The emission pass: ln b_k(x_t) for every state k and frame t of a sequence.
//!
//! This is the densest arithmetic of training and scoring (a 9-D full covariance costs 45
//! multiply-adds per state and frame for the triangular product L⁻¹x), so it is laid out for
//! the vector unit:
//!
//! * **Frames in lanes.** Frames are taken in blocks of [`LANES`]; a block is transposed once
//!   into `x[j][lane]` (dimension j of frame t0 + lane), and every arithmetic step of the
//!   Mahalanobis term is one operation on a `[f64; LANES]`, which the compiler maps to one
//!   vector instruction (AVX-512), two (AVX) or four (SSE2).
//! * **All states per block.** The block stays in registers (or L1) while all N states are
//!   evaluated on it, so the frames are read once per E-step instead of once per state, and
//!   no intermediate row is written back to memory.
//! * **Same arithmetic in every lane and on every CPU.** Each lane performs exactly the
//!   scalar sequence z_i = −(L⁻¹μ)_i + Σ_{j≤i} (L⁻¹)_ij x_j, m = Σ_i z_i², ln b = c − m/2,
//!   in that order, with separate multiplies and adds (Rust never fuses them into FMA). The
//!   result is therefore bit-identical whichever instruction set [`emissions`] dispatches to
//!   at run time, and identical to the earlier state-by-state implementation.
//!
//! [`crate::simd::multiversion!`] picks AVX-512F or AVX when the running CPU has them;
//! nothing needs `-C target-cpu` at build time.

use crate::{CovarianceType, Gaussian};

/// Frames evaluated together: one AVX-512 register of f64.
pub(crate) const LANES: usize = 8;

pub(crate) type Block = [f64; LANES];

/// Where a block's emissions go.
pub(crate) struct Out<'a> {
    /// ln b_k(x_t), T×N, if wanted (the scaled E-step only needs them when it falls back
    /// to log space, and then recomputes them).
    pub(crate) log_b: Option<&'a mut [f64]>,
    /// For the scaled E-step: b_k(x_t) / max_j b_j(x_t) (T×N) and ln max_j b_j(x_t) (T).
    pub(crate) scaled: Option<(&'a mut [f64], &'a mut [f64])>,
    /// Scratch: one block of ln b per state (N blocks).
    pub(crate) tile: &'a mut Vec<Block>,
}

crate::simd::multiversion!(
    /// Fills `out` for the frames of `data` (frame-major, `d` values per frame).
    pub(crate) fn emissions(states: &[Gaussian], data: &[f64], d: usize, out: Out<'_>)
        => emissions_portable
);

/// The kernel, written once; inlined into each instruction-set copy of [`emissions`].
/// Dimensions up to 12 get a copy with D known at compile time (fully unrolled triangle,
/// block held in registers).
#[inline(always)]
fn emissions_portable(states: &[Gaussian], data: &[f64], d: usize, mut out: Out<'_>) {
    let n = states.len();
    if out.tile.len() < n {
        out.tile.resize(n, [0.0; LANES]);
    }
    macro_rules! fixed {
        ($($n:literal)*) => {
            match d {
                $($n => return blocks::<$n>(states, data, &mut out),)*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12);
    blocks_dyn(states, data, d, &mut out);
}

/// Transposes frames t0..t0+LANES (zero past the end) into `x`.
#[inline(always)]
fn gather(data: &[f64], d: usize, t0: usize, x: &mut [Block]) -> usize {
    let frames = data[t0 * d..].chunks_exact(d).take(LANES);
    let mut lanes = 0;
    for (l, f) in frames.enumerate() {
        for (xj, v) in x.iter_mut().zip(f) {
            xj[l] = *v;
        }
        lanes = l + 1;
    }
    for xj in x.iter_mut() {
        xj[lanes..].iter_mut().for_each(|v| *v = 0.0);
    }
    lanes
}

#[inline(always)]
fn blocks<const D: usize>(states: &[Gaussian], data: &[f64], out: &mut Out<'_>) {
    let t_len = data.len() / D;
    let mut x = [[0.0; LANES]; D];
    for t0 in (0..t_len).step_by(LANES) {
        let lanes = gather(data, D, t0, &mut x);
        for (g, tile) in states.iter().zip(out.tile.iter_mut()) {
            let m = match g.kind() {
                CovarianceType::Full => maha_full::<D>(g.inv_chol_packed(), g.whitened_mean(), &x),
                CovarianceType::Diagonal => maha_diag(g.inv_chol_packed(), g.whitened_mean(), &x),
            };
            log_density(g.log_norm(), &m, tile);
        }
        store(out, states.len(), t0, lanes);
    }
}

/// [`blocks`] for a dimension only known at run time (D > 12).
#[inline(always)]
fn blocks_dyn(states: &[Gaussian], data: &[f64], d: usize, out: &mut Out<'_>) {
    let t_len = data.len() / d;
    let mut x = vec![[0.0; LANES]; d];
    for t0 in (0..t_len).step_by(LANES) {
        let lanes = gather(data, d, t0, &mut x);
        for (g, tile) in states.iter().zip(out.tile.iter_mut()) {
            let m = match g.kind() {
                CovarianceType::Full => maha_full_dyn(g.inv_chol_packed(), g.whitened_mean(), &x),
                CovarianceType::Diagonal => maha_diag(g.inv_chol_packed(), g.whitened_mean(), &x),
            };
            log_density(g.log_norm(), &m, tile);
        }
        store(out, states.len(), t0, lanes);
    }
}

/// ln b = c − m/2 per lane.
#[inline(always)]
fn log_density(log_norm: f64, m: &Block, out: &mut Block) {
    for l in 0..LANES {
        out[l] = log_norm - 0.5 * m[l];
    }
}

/// Writes the block's rows of `log_b` (and of `b` and `shift`) from `out.tile`. The
/// per-frame maximum and the exponentials are taken across the lanes (frames), state by
/// state in ascending order, exactly as a per-frame loop would.
#[inline(always)]
fn store(out: &mut Out<'_>, n: usize, t0: usize, lanes: usize) {
    let tile = &out.tile[..n];
    if let Some(log_b) = out.log_b.as_mut() {
        let rows = &mut log_b[t0 * n..(t0 + lanes) * n];
        for (k, lb) in tile.iter().enumerate() {
            for (row, v) in rows.chunks_exact_mut(n).zip(lb) {
                row[k] = *v;
            }
        }
    }
    let Some((b, shift)) = out.scaled.as_mut() else {
        return;
    };
    let mut mx = [f64::NEG_INFINITY; LANES];
    for lb in tile {
        for l in 0..LANES {
            mx[l] = mx[l].max(lb[l]);
        }
    }
    shift[t0..t0 + lanes].copy_from_slice(&mx[..lanes]);
    let rows = &mut b[t0 * n..(t0 + lanes) * n];
    for (k, lb) in tile.iter().enumerate() {
        let mut e = [0.0; LANES];
        for l in 0..LANES {
            e[l] = crate::simd::exp_nonpositive(lb[l] - mx[l]);
        }
        for (row, v) in rows.chunks_exact_mut(n).zip(&e) {
            row[k] = *v;
        }
    }
}

/// ‖L⁻¹x − L⁻¹μ‖² per lane, L⁻¹ packed row by row (D ≤ 12).
///
/// The loop over lanes is the only loop left after [`crate::simd::unroll12!`]: its body is the whole
/// unrolled triangle with every z_i in a register, and the loop vectoriser turns it into
/// one vector instruction per scalar step (the lanes are contiguous in `x` and `maha`).
/// The triangle is walked column by column (z_i += (L⁻¹)_ij x_j for all i ≥ j, j
/// ascending): each z_i still sums its terms in the order j = 0..i, as the row-wise
/// formula does, but the D accumulators are independent, so their additions overlap.
// The unrolled indices are constants, so some `J <= I` tests are trivially true (J = 0).
#[allow(clippy::absurd_extreme_comparisons)]
#[inline(always)]
fn maha_full<const D: usize>(inv: &[f64], shift: &[f64], x: &[Block; D]) -> Block {
    let inv = &inv[..D * (D + 1) / 2];
    let shift = &shift[..D];
    let mut maha = [0.0; LANES];
    for l in 0..LANES {
        let mut z = [0.0; D];
        crate::simd::unroll12!(I, {
            if I < D {
                z[I] = -shift[I];
            }
        });
        crate::simd::unroll12!(J, {
            if J < D {
                let xj = x[J][l];
                crate::simd::unroll12!(I, {
                    if J <= I && I < D {
                        z[I] += inv[I * (I + 1) / 2 + J] * xj;
                    }
                });
            }
        });
        let mut m = 0.0;
        crate::simd::unroll12!(I, {
            if I < D {
                m += z[I] * z[I];
            }
        });
        maha[l] = m;
    }
    maha
}

#[inline(always)]
fn maha_full_dyn(inv: &[f64], shift: &[f64], x: &[Block]) -> Block {
    let mut maha = [0.0; LANES];
    let mut row = 0;
    for (i, &c) in shift.iter().enumerate() {
        let mut z = [-c; LANES];
        for (p, xj) in inv[row..=row + i].iter().zip(x) {
            for l in 0..LANES {
                z[l] += p * xj[l];
            }
        }
        for l in 0..LANES {
            maha[l] += z[l] * z[l];
        }
        row += i + 1;
    }
    maha
}

/// Σ_i (x_i/σ_i − μ_i/σ_i)² per lane.
#[inline(always)]
fn maha_diag(inv: &[f64], shift: &[f64], x: &[Block]) -> Block {
    let mut maha = [0.0; LANES];
    for ((p, c), xi) in inv.iter().zip(shift).zip(x) {
        for l in 0..LANES {
            let z = p * xi[l] - c;
            maha[l] += z * z;
        }
    }
    maha
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Every dispatch path (fixed D, run-time D, both covariance kinds, a partial last block)
    /// against the scalar density.
    #[test]
    fn block_kernel_matches_the_scalar_density() {
        for (d, t_len) in [(1usize, 3usize), (3, 17), (9, 8), (9, 21), (14, 11)] {
            let mut states = Vec::new();
            for k in 0..4 {
                let mean: Vec<f64> = (0..d).map(|i| (i as f64 * 0.3 + k as f64).sin()).collect();
                let mut cov = vec![0.0; d * d];
                for i in 0..d {
                    for j in 0..d {
                        cov[i * d + j] = 0.2 * (-((i as f64 - j as f64).abs())).exp();
                    }
                    cov[i * d + i] += 0.1 + 0.05 * k as f64;
                }
                let kind = if k == 3 {
                    CovarianceType::Diagonal
                } else {
                    CovarianceType::Full
                };
                states.push(Gaussian::new(mean, cov, kind, k).unwrap());
            }
            let data: Vec<f64> = (0..t_len * d)
                .map(|i| (i as f64 * 0.77).cos() * 1.3)
                .collect();
            let n = states.len();
            let mut tile = Vec::new();
            let mut log_b = vec![f64::NAN; t_len * n + 1];
            let (mut b, mut shift) = (vec![f64::NAN; t_len * n + 1], vec![f64::NAN; t_len + 1]);
            let out = Out {
                log_b: Some(&mut log_b),
                scaled: Some((&mut b, &mut shift)),
                tile: &mut tile,
            };
            emissions(&states, &data, d, out);
            assert!(log_b[t_len * n].is_nan(), "wrote past the last frame");
            assert!(b[t_len * n].is_nan() && shift[t_len].is_nan());
            let mut portable = vec![f64::NAN; t_len * n];
            let out = Out {
                log_b: Some(&mut portable),
                scaled: None,
                tile: &mut tile,
            };
            emissions_portable(&states, &data, d, out);
            assert_eq!(&log_b[..t_len * n], &portable[..], "dispatch changed bits");
            for t in 0..t_len {
                let row = &log_b[t * n..(t + 1) * n];
                let mx = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(shift[t], mx);
                for k in 0..n {
                    assert_relative_eq!(b[t * n + k], (row[k] - mx).exp(), max_relative = 1e-15);
                }
            }
            let mut scratch = vec![0.0; d];
            for t in 0..t_len {
                for (k, g) in states.iter().enumerate() {
                    let want = g.log_density(&data[t * d..(t + 1) * d], &mut scratch);
                    assert_relative_eq!(log_b[t * n + k], want, max_relative = 1e-12);
                }
            }
        }
    }
}
