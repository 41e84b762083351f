//! The scaled forward-backward recursion of the E-step (Rabiner's scaling, on emissions
//! shifted by their per-frame maximum), specialised for left-to-right models.
//!
//! A left-to-right transition matrix lives on three diagonals (stay i→i, next i→i+1,
//! skip i→i+2), so each recursion step is a few multiply-adds per state with no loop over
//! predecessors. With N ≈ 10 such a step is short, and loop overhead and bounds checks
//! dominate unless the state count is known at compile time: [`forward_backward`]
//! dispatches N ≤ 12 to copies with N a constant ([`Fixed`]) and everything else to one
//! run-time copy ([`Dynamic`]), all from the same source. Topologies without the skip get
//! their own copies that leave the skip term out; it is exactly +0 there (a finite,
//! non-negative value times a zero probability), so the sums are bit-identical.

/// A state count, either a compile-time constant or a run-time value.
trait Width: Copy {
    fn n(self) -> usize;
}

#[derive(Clone, Copy)]
struct Fixed<const N: usize>;

impl<const N: usize> Width for Fixed<N> {
    #[inline(always)]
    fn n(self) -> usize {
        N
    }
}

#[derive(Clone, Copy)]
struct Dynamic(usize);

impl Width for Dynamic {
    #[inline(always)]
    fn n(self) -> usize {
        self.0
    }
}

/// Largest N + 2 whose w row is kept on the stack.
const MAX_PADDED: usize = 16;

/// Caller-owned buffers of [`forward_backward`]; all grow on demand and are reused.
#[derive(Debug, Default, Clone)]
pub(crate) struct Buffers {
    /// b_t(j) / max_j b_t(j), T×N.
    pub(crate) b: Vec<f64>,
    /// ln max_j b_t(j).
    pub(crate) shift: Vec<f64>,
    /// α̂ (T×N), normalised per frame.
    pub(crate) alpha: Vec<f64>,
    /// β̂ (T×N), with the forward scales.
    pub(crate) beta: Vec<f64>,
    /// c_t, the forward normalisers.
    pub(crate) scale: Vec<f64>,
    /// w = b_{t+1} ⊙ β̂_{t+1} with two zeros of padding, when N + 2 > [`MAX_PADDED`]
    /// (otherwise it lives on the stack).
    w: Vec<f64>,
    /// Per-frame ξ terms on the diagonals (T rows of 2N or 3N).
    terms: Vec<f64>,
    /// The three diagonals of the transition matrix, N + 2 each, zero-padded.
    diag: Vec<f64>,
}

/// Expected counts of one sequence.
pub(crate) struct Counts<'a> {
    /// γ, state-major (N×T).
    pub(crate) gamma: &'a mut [f64],
    /// Σ_t ξ_t(i, i+k) for k = 0, 1, 2: three rows of N + 2.
    pub(crate) xi: &'a mut [f64],
}

impl Buffers {
    /// `b` and `shift` sized for T frames, for the emission pass to fill.
    pub(crate) fn emission_buffers(&mut self, t_len: usize, n: usize) -> (&mut [f64], &mut [f64]) {
        grow(&mut self.b, t_len * n);
        grow(&mut self.shift, t_len);
        (&mut self.b[..t_len * n], &mut self.shift[..t_len])
    }
}

/// Runs the scaled recursion over T frames with the row-major N×N `trans` and fills
/// `counts`; `buf.b` and `buf.shift` must hold the frames' shifted emissions (see
/// [`Buffers::emission_buffers`]). Returns ln P(O), or `None` if a normaliser underflows or
/// overflows (the caller then falls back to log space; `counts` may be partly written).
pub(crate) fn forward_backward(
    t_len: usize,
    trans: &[f64],
    n: usize,
    skip: bool,
    buf: &mut Buffers,
    counts: Counts<'_>,
) -> Option<f64> {
    macro_rules! fixed {
        ($($k:literal)*) => {
            match (n, skip) {
                $(($k, false) => return run::<_, false>(Fixed::<$k>, t_len, trans, buf, counts),)*
                $(($k, true) => return run::<_, true>(Fixed::<$k>, t_len, trans, buf, counts),)*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12);
    if skip {
        run::<_, true>(Dynamic(n), t_len, trans, buf, counts)
    } else {
        run::<_, false>(Dynamic(n), t_len, trans, buf, counts)
    }
}

fn grow(v: &mut Vec<f64>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

#[inline(always)]
fn run<W: Width, const SKIP: bool>(
    width: W,
    t_len: usize,
    trans: &[f64],
    buf: &mut Buffers,
    counts: Counts<'_>,
) -> Option<f64> {
    let n = width.n();
    let np = n + 2;
    let tn = t_len * n;
    grow(&mut buf.alpha, tn);
    grow(&mut buf.beta, tn);
    grow(&mut buf.scale, t_len);
    grow(&mut buf.w, np);
    grow(&mut buf.diag, 3 * np);
    let Buffers {
        b,
        shift,
        alpha,
        beta,
        scale,
        w,
        terms,
        diag,
    } = buf;
    let (b, alpha, beta) = (&b[..tn], &mut alpha[..tn], &mut beta[..tn]);
    let (shift, scale) = (&shift[..t_len], &mut scale[..t_len]);
    for (k, d) in diag.chunks_exact_mut(np).take(3).enumerate() {
        for (i, v) in d.iter_mut().enumerate() {
            *v = if i + k < n { trans[i * n + i + k] } else { 0.0 };
        }
    }
    let (stay, rest) = diag.split_at(np);
    let (next, skip) = rest.split_at(np);
    let (stay, next, skip) = (&stay[..np], &next[..np], &skip[..np]);

    // Forward, normalised per frame: α̂_t = α_t / Π c.
    let mut ll = 0.0;
    for t in 0..t_len {
        let bt = &b[t * n..(t + 1) * n];
        if t == 0 {
            alpha[0] = bt[0];
            alpha[1..n].iter_mut().for_each(|a| *a = 0.0);
        } else {
            let (prev, cur) = alpha[(t - 1) * n..(t + 1) * n].split_at_mut(n);
            let (prev, cur) = (&prev[..n], &mut cur[..n]);
            cur[0] = prev[0] * stay[0] * bt[0];
            if n > 1 {
                cur[1] = (prev[1] * stay[1] + prev[0] * next[0]) * bt[1];
            }
            for j in 2..n {
                let s = prev[j] * stay[j] + prev[j - 1] * next[j - 1];
                let s = if SKIP {
                    s + prev[j - 2] * skip[j - 2]
                } else {
                    s
                };
                cur[j] = s * bt[j];
            }
        }
        let cur = &mut alpha[t * n..(t + 1) * n];
        let c: f64 = cur.iter().sum();
        if !(c > 1e-290 && c.is_finite()) {
            return None;
        }
        let inv = 1.0 / c;
        cur.iter_mut().for_each(|a| *a *= inv);
        scale[t] = c;
        ll += c.ln() + shift[t];
    }

    // Backward with the same scales, and in the same sweep, as soon as β̂_t is known:
    // γ_t(i) = α̂_t(i) β̂_t(i) / Σ_i α̂_t(i) β̂_t(i), stored state-major, and the terms
    // ξ_t(i,j) = α̂_t(i) a_ij b_{t+1}(j) β̂_{t+1}(j) / c_{t+1} on the diagonals, stored per
    // frame in `terms` and summed afterwards in ascending t (the order of a forward sweep,
    // so the sums do not depend on this loop running backwards).
    let gamma = &mut counts.gamma[..tn];
    let k_diag = if SKIP { 3 } else { 2 };
    let row_len = k_diag * n;
    grow(terms, t_len * row_len);
    let terms = &mut terms[..t_len * row_len];
    let gamma_at = |t: usize, alpha: &[f64], beta: &[f64], gamma: &mut [f64]| -> bool {
        let a_row = &alpha[t * n..(t + 1) * n];
        let b_row = &beta[t * n..(t + 1) * n];
        let z: f64 = a_row.iter().zip(b_row).map(|(a, b)| a * b).sum();
        if !(z > 1e-290 && z.is_finite()) {
            return false;
        }
        let inv = 1.0 / z;
        for i in 0..n {
            gamma[i * t_len + t] = a_row[i] * b_row[i] * inv;
        }
        true
    };
    beta[tn - n..].iter_mut().for_each(|v| *v = 1.0);
    if !gamma_at(t_len - 1, alpha, beta, gamma) {
        return None;
    }
    for t in (0..t_len - 1).rev() {
        let (cur, nb) = beta[t * n..(t + 2) * n].split_at_mut(n);
        let (cur, nb) = (&mut cur[..n], &nb[..n]);
        let bn = &b[(t + 1) * n..(t + 2) * n];
        // w_{t+1} = b_{t+1} ⊙ β̂_{t+1}, zero-padded past N.
        let mut wn = [0.0; MAX_PADDED];
        let wn: &mut [f64] = if np <= MAX_PADDED {
            &mut wn[..np]
        } else {
            let w = &mut w[..np];
            w.iter_mut().for_each(|v| *v = 0.0);
            w
        };
        for j in 0..n {
            wn[j] = bn[j] * nb[j];
        }
        let wn = &wn[..np];
        let inv = 1.0 / scale[t + 1];
        for i in 0..n {
            let s = stay[i] * wn[i] + next[i] * wn[i + 1];
            let s = if SKIP { s + skip[i] * wn[i + 2] } else { s };
            cur[i] = s * inv;
        }
        // A non-finite β̂ makes z non-finite below, so it is caught there.
        if !gamma_at(t, alpha, beta, gamma) {
            return None;
        }
        let a_row = &alpha[t * n..(t + 1) * n];
        let tr = &mut terms[t * row_len..(t + 1) * row_len];
        let (t0, rest) = tr.split_at_mut(n);
        let (t1, t2) = rest.split_at_mut(n);
        for i in 0..n {
            let ai = a_row[i] * inv;
            t0[i] = ai * stay[i] * wn[i];
            t1[i] = ai * next[i] * wn[i + 1];
            if SKIP {
                t2[i] = ai * skip[i] * wn[i + 2];
            }
        }
    }
    let (x0, rest) = counts.xi.split_at_mut(np);
    let (x1, x2) = rest.split_at_mut(np);
    let (x0, x1, x2) = (&mut x0[..n], &mut x1[..n], &mut x2[..n]);
    x0.iter_mut()
        .chain(x1.iter_mut())
        .chain(x2.iter_mut())
        .for_each(|v| *v = 0.0);
    for tr in terms.chunks_exact(row_len).take(t_len - 1) {
        let (t0, rest) = tr.split_at(n);
        let (t1, t2) = rest.split_at(n);
        for i in 0..n {
            x0[i] += t0[i];
            x1[i] += t1[i];
            if SKIP {
                x2[i] += t2[i];
            }
        }
    }
    Some(ll)
}
