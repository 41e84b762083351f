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

// ---------------------------------------------------------------- one frame, states in lanes

/// The emission parameters of many states (e.g. every state of every model in a database),
/// packed for [`frame_emissions`]: one frame against all of them, with **states in lanes**.
///
/// Block b holds states b·LANES .. b·LANES + LANES; per block, [`LANES`]-wide rows of the
/// packed L⁻¹ (row by row, a diagonal covariance with explicit zeros off the diagonal),
/// of L⁻¹μ and of the normalising constant. Lanes past the last state are zero and give
/// ln b = 0. Each lane performs exactly the scalar sequence of the frames-in-lanes pass
/// above (z_i = −(L⁻¹μ)_i + Σ_{j≤i} (L⁻¹)_ij x_j in ascending j, m = Σ_i z_i² in ascending i,
/// ln b = c − m/2; the zeros of a diagonal state add exact zeros), so the online recogniser's
/// emissions are bit-identical to those of batch scoring and training.
#[derive(Debug, Clone)]
pub(crate) struct StateLanes {
    d: usize,
    /// blocks × D(D+1)/2.
    inv: Vec<Block>,
    /// blocks × D.
    shift: Vec<Block>,
    /// blocks.
    log_norm: Vec<Block>,
}

impl StateLanes {
    /// Packs `states`, all of dimension `d`.
    pub(crate) fn new<'a>(d: usize, states: impl IntoIterator<Item = &'a Gaussian>) -> Self {
        let p = d * (d + 1) / 2;
        let mut out = StateLanes {
            d,
            inv: Vec::new(),
            shift: Vec::new(),
            log_norm: Vec::new(),
        };
        for (k, g) in states.into_iter().enumerate() {
            let (b, l) = (k / LANES, k % LANES);
            if l == 0 {
                out.inv.resize((b + 1) * p, [0.0; LANES]);
                out.shift.resize((b + 1) * d, [0.0; LANES]);
                out.log_norm.push([0.0; LANES]);
            }
            let packed = g.inv_chol_packed();
            for i in 0..d {
                for j in 0..=i {
                    out.inv[b * p + i * (i + 1) / 2 + j][l] = match g.kind() {
                        CovarianceType::Full => packed[i * (i + 1) / 2 + j],
                        CovarianceType::Diagonal if i == j => packed[i],
                        CovarianceType::Diagonal => 0.0,
                    };
                }
                out.shift[b * d + i][l] = g.whitened_mean()[i];
            }
            out.log_norm[b][l] = g.log_norm();
        }
        out
    }

    /// Number of lanes (states rounded up to a multiple of [`LANES`]): the length of the
    /// output of [`frame_emissions`].
    pub(crate) fn lanes(&self) -> usize {
        self.log_norm.len() * LANES
    }
}

crate::simd::multiversion!(
    /// ln b_k(x) of one frame `x` (D values) for every packed state, into `out`
    /// ([`StateLanes::lanes`] values).
    pub(crate) fn frame_emissions(p: &StateLanes, x: &[f64], out: &mut [f64])
        => frame_emissions_portable
);

/// The kernel of [`frame_emissions`], for inlining into a caller's own instruction-set copy.
#[inline(always)]
pub(crate) fn frame_emissions_portable(p: &StateLanes, x: &[f64], out: &mut [f64]) {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match p.d {
                $($n => return lanes_fixed::<$n>(p, x, out),)*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12);
    lanes_dyn(p, x, out);
}

// The unrolled indices are constants, so some `J <= I` tests are trivially true (J = 0).
#[allow(clippy::absurd_extreme_comparisons)]
#[inline(always)]
fn lanes_fixed<const D: usize>(p: &StateLanes, x: &[f64], out: &mut [f64]) {
    let Some(x) = x.get(..D) else { return };
    let pk = D * (D + 1) / 2;
    let blocks = p
        .inv
        .chunks_exact(pk)
        .zip(p.shift.chunks_exact(D))
        .zip(p.log_norm.iter().zip(out.chunks_exact_mut(LANES)));
    for ((inv, shift), (c, o)) in blocks {
        let (inv, shift) = (&inv[..pk], &shift[..D]);
        let mut maha = [0.0; LANES];
        for l in 0..LANES {
            let mut z = [0.0; D];
            crate::simd::unroll12!(I, {
                if I < D {
                    z[I] = -shift[I][l];
                }
            });
            crate::simd::unroll12!(J, {
                if J < D {
                    let xj = x[J];
                    crate::simd::unroll12!(I, {
                        if J <= I && I < D {
                            z[I] += inv[I * (I + 1) / 2 + J][l] * xj;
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
        for l in 0..LANES {
            o[l] = c[l] - 0.5 * maha[l];
        }
    }
}

#[inline(always)]
fn lanes_dyn(p: &StateLanes, x: &[f64], out: &mut [f64]) {
    let d = p.d;
    let pk = d * (d + 1) / 2;
    let blocks = p
        .inv
        .chunks_exact(pk)
        .zip(p.shift.chunks_exact(d))
        .zip(p.log_norm.iter().zip(out.chunks_exact_mut(LANES)));
    for ((inv, shift), (c, o)) in blocks {
        let mut maha = [0.0; LANES];
        let mut row = 0;
        for (i, sh) in shift.iter().enumerate() {
            let mut z = [0.0; LANES];
            for l in 0..LANES {
                z[l] = -sh[l];
            }
            for (pj, xj) in inv[row..=row + i].iter().zip(x) {
                for l in 0..LANES {
                    z[l] += pj[l] * xj;
                }
            }
            for l in 0..LANES {
                maha[l] += z[l] * z[l];
            }
            row += i + 1;
        }
        for l in 0..LANES {
            o[l] = c[l] - 0.5 * maha[l];
        }
    }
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

    /// States in lanes against the frames-in-lanes pass, bit for bit: every dispatch path
    /// (fixed and run-time D, both covariance kinds, a partial last block).
    #[test]
    fn state_lanes_match_the_batch_pass_bit_for_bit() {
        for (d, n) in [(1usize, 3usize), (3, 17), (9, 8), (9, 21), (14, 11)] {
            let states: Vec<Gaussian> = (0..n)
                .map(|k| {
                    let mean: Vec<f64> =
                        (0..d).map(|i| (i as f64 * 0.3 + k as f64).sin()).collect();
                    let mut cov = vec![0.0; d * d];
                    for i in 0..d {
                        for j in 0..d {
                            cov[i * d + j] = 0.2 * (-((i as f64 - j as f64).abs())).exp();
                        }
                        cov[i * d + i] += 0.1 + 0.05 * k as f64;
                    }
                    let kind = if k % 3 == 2 {
                        CovarianceType::Diagonal
                    } else {
                        CovarianceType::Full
                    };
                    Gaussian::new(mean, cov, kind, k).unwrap()
                })
                .collect();
            let packed = StateLanes::new(d, &states);
            assert_eq!(packed.lanes(), n.div_ceil(LANES) * LANES);
            for t in 0..5 {
                let x: Vec<f64> = (0..d).map(|i| ((t * d + i) as f64 * 0.77).cos()).collect();
                let mut got = vec![f64::NAN; packed.lanes()];
                frame_emissions(&packed, &x, &mut got);
                let mut portable = vec![f64::NAN; packed.lanes()];
                frame_emissions_portable(&packed, &x, &mut portable);
                assert_eq!(
                    got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    portable.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "dispatch changed bits"
                );
                let mut want = vec![f64::NAN; n];
                let mut tile = Vec::new();
                let out = Out {
                    log_b: Some(&mut want),
                    scaled: None,
                    tile: &mut tile,
                };
                emissions(&states, &x, d, out);
                for k in 0..n {
                    assert_eq!(got[k].to_bits(), want[k].to_bits(), "d {d} state {k}");
                }
                assert!(got[n..].iter().all(|v| *v == 0.0), "padding lanes");
            }
        }
    }
}
