//! Invariants of the histogram crate (issue 3): probabilities sum to 1, marginalising in
//! either order agrees, add-then-remove restores, serialisation round-trips — plus the
//! tolerance shortcut agreeing with an explicit convolution and keys round-tripping.

use proptest::prelude::*;
use sparse_histogram::{
    CellKey, ConditionalTable, Discretizer, DiscretizerBuilder, Kernel, Region, SparseHistogram,
};

/// A 4-D grid with both kinds of dimension: X, Y linear (1 unit bins), θ angular (8 bins),
/// Z linear with a range.
fn grid() -> Discretizer {
    Discretizer::builder()
        .linear("X", 0.0, 1.0)
        .linear("Y", -2.0, 0.5)
        .angular("θ", 8)
        .linear_in("Z", 0.0, 0.25, 0.0, 4.0)
        .build()
        .expect("valid grid")
}

fn state() -> impl Strategy<Value = [f64; 4]> {
    (-20.0..20.0f64, -5.0..5.0f64, -10.0..10.0f64, 0.0..4.0f64)
        .prop_map(|(a, b, c, d)| [a, b, c, d])
}

/// Integer-valued weights keep sums exact, so equalities below are exact too; the
/// fractional cases use tolerances.
fn samples() -> impl Strategy<Value = Vec<([f64; 4], f64)>> {
    prop::collection::vec((state(), 1u32..5), 1..40)
        .prop_map(|v| v.into_iter().map(|(s, w)| (s, f64::from(w))).collect())
}

fn histogram(g: &Discretizer, samples: &[([f64; 4], f64)]) -> SparseHistogram {
    let mut h = SparseHistogram::new(g.layout());
    for (s, w) in samples {
        h.add(g.cell(s).expect("in-range state"), *w)
            .expect("positive weight");
    }
    h
}

proptest! {
    #[test]
    fn probabilities_sum_to_one(samples in samples()) {
        let g = grid();
        let h = histogram(&g, &samples);
        let s: f64 = h.iter_normalized().expect("non-empty").map(|e| e.1).sum();
        prop_assert!((s - 1.0).abs() < 1e-12);
        let by_cell: f64 = h.iter().map(|(k, _)| h.prob(k).expect("non-empty")).sum();
        prop_assert!((by_cell - 1.0).abs() < 1e-12);
        // Marginals are distributions too.
        let xy = h.marginalize(&[0, 1]).expect("valid dims");
        let s: f64 = xy.iter_normalized().expect("non-empty").map(|e| e.1).sum();
        prop_assert!((s - 1.0).abs() < 1e-12);
    }

    #[test]
    fn marginalising_in_either_order_agrees(samples in samples(), a in 0usize..4, b in 0usize..4) {
        prop_assume!(a != b);
        let g = grid();
        let h = histogram(&g, &samples);
        let (lo, hi) = (a.min(b), a.max(b));
        // Out `a` then `b` (whose index shifts down if it was above `a`), and the other way.
        let shifted = |first: usize, second: usize| if second > first { second - 1 } else { second };
        let ab = h.sum_out(&[a]).and_then(|m| m.sum_out(&[shifted(a, b)])).expect("valid dims");
        let ba = h.sum_out(&[b]).and_then(|m| m.sum_out(&[shifted(b, a)])).expect("valid dims");
        let both = h.sum_out(&[lo, hi]).expect("valid dims");
        prop_assert_eq!(&ab, &both);
        prop_assert_eq!(&ba, &both);
        prop_assert_eq!(both.total(), h.total());
    }

    #[test]
    fn add_then_remove_restores(base in samples(), extra in samples(), frac in 0.01..10.0f64) {
        let g = grid();
        let mut h = histogram(&g, &base);
        let before = h.clone();
        let extra: Vec<(CellKey, f64)> =
            extra.iter().map(|(s, w)| (g.cell(s).expect("in range"), w * frac)).collect();
        for (k, w) in &extra {
            h.add(*k, *w).expect("positive weight");
        }
        for (k, w) in extra.iter().rev() {
            h.remove(*k, *w).expect("weight was added");
        }
        prop_assert_eq!(h.len(), before.len());
        prop_assert!((h.total() - before.total()).abs() <= 1e-9 * before.total());
        for ((k1, w1), (k2, w2)) in h.iter().zip(before.iter()) {
            prop_assert_eq!(k1, k2);
            prop_assert!((w1 - w2).abs() <= 1e-9 * w2);
        }
    }

    #[test]
    fn unit_add_then_remove_restores_exactly(base in samples(), extra in samples()) {
        let g = grid();
        let mut h = histogram(&g, &base);
        let before = h.clone();
        for (s, w) in &extra {
            h.add(g.cell(s).expect("in range"), *w).expect("positive weight");
        }
        for (s, w) in &extra {
            h.remove(g.cell(s).expect("in range"), *w).expect("weight was added");
        }
        prop_assert_eq!(h, before);
    }

    #[test]
    fn serialisation_round_trips(samples in samples(), frac in 0.001..1.0f64) {
        let g = grid();
        let mut h = histogram(&g, &samples);
        h.add(g.cell(&samples[0].0).expect("in range"), frac).expect("positive weight");
        let json = serde_json::to_string(&h).expect("serialisable");
        let back: SparseHistogram = serde_json::from_str(&json).expect("valid data");
        prop_assert_eq!(&back, &h);
        prop_assert_eq!(serde_json::to_string(&back).expect("serialisable"), json);

        let mut t = ConditionalTable::new(g.clone(), g.clone());
        for (i, (s, w)) in samples.iter().enumerate() {
            t.observe_weighted(i as u32 % 3, s, &samples[(i + 1) % samples.len()].0, *w)
                .expect("in range");
        }
        let json = serde_json::to_string(&t).expect("serialisable");
        let back: ConditionalTable = serde_json::from_str(&json).expect("valid data");
        prop_assert_eq!(back, t);
    }

    #[test]
    fn tolerance_shortcut_equals_explicit_convolution(
        samples in samples(),
        r in (0u32..2, 0u32..2, 0u32..3),
        lo in -10i64..10,
        width in 0i64..6,
    ) {
        let g = grid();
        let h = histogram(&g, &samples);
        let k = Kernel::uniform_box(&[r.0, r.1, r.2, 0]).expect("small kernel");
        let region = Region::cell_box(g.layout(), &[Some((lo, lo + width)), None, Some((lo, lo + 2)), None])
            .expect("valid box");
        let direct = h.convolve(&k).expect("in key range").mass_in(&region).expect("same grid");
        let shortcut = h.mass_in_blurred(&region, &k).expect("same grid");
        prop_assert!((direct - shortcut).abs() <= 1e-9 * h.total());
        prop_assert!((h.convolve(&k).expect("in key range").total() - h.total()).abs() <= 1e-9 * h.total());
    }

    #[test]
    fn blurred_mass_of_a_box_equals_that_of_its_cells(
        cells in prop::collection::vec((0i64..6, 0i64..4, 1u32..4), 1..20),
        k in prop::collection::vec(((-2i32..3, -2i32..3), 1u32..4), 1..6),
        bx in (0i64..6, 0i64..3, 0i64..4, 0i64..5),
    ) {
        // Bounded X (keys end at the range: spreading past it falls off) and a wrapping θ.
        let g = Discretizer::builder()
            .linear_in("X", 0.0, 1.0, 0.0, 5.5)
            .angular("θ", 4)
            .build()
            .expect("valid grid");
        let l = g.layout();
        let mut h = SparseHistogram::new(l);
        for (x, t, w) in cells {
            h.add(l.encode(&[x, t]).expect("in range"), f64::from(w)).expect("positive");
        }
        let kernel = Kernel::new(2, k.into_iter().map(|((a, b), w)| (vec![a, b], f64::from(w))))
            .expect("valid kernel");
        let (x0, dx, t0, dt) = bx;
        let boxed = Region::cell_box(l, &[Some((x0, x0 + dx)), Some((t0, t0 + dt))]).expect("valid box");
        let (lo, hi) = l.index_bounds(0).expect("dim 0");
        let listed = Region::cells(
            l,
            (lo..=hi).flat_map(|x| (0..4).map(move |t| (x, t)))
                .map(|(x, t)| l.encode(&[x, t]).expect("in range"))
                .filter(|c| boxed.contains(*c)),
        );
        let a = h.mass_in_blurred(&boxed, &kernel).expect("same grid");
        let b = h.mass_in_blurred(&listed, &kernel).expect("same grid");
        prop_assert!((a - b).abs() <= 1e-9 * h.total(), "box {} vs cells {}", a, b);
    }

    #[test]
    fn merge_equals_observing_both(a in samples(), b in samples()) {
        let g = grid();
        let mut merged = histogram(&g, &a);
        merged.merge(&histogram(&g, &b)).expect("same grid");
        let both: Vec<_> = a.iter().chain(&b).cloned().collect();
        prop_assert_eq!(merged, histogram(&g, &both));
    }

    #[test]
    fn dirichlet_smoothing_sums_to_one_over_the_support(
        cells in prop::collection::vec((0i64..4, 0i64..3, 1u32..5), 0..12),
        alpha in 0.01..5.0f64,
    ) {
        // A fully bounded 4 × 3 grid: the support is every one of its 12 cells.
        let g = Discretizer::builder()
            .linear_in("X", 0.0, 1.0, 0.0, 3.5)
            .angular("θ", 3)
            .build()
            .expect("valid grid");
        let mut h = SparseHistogram::new(g.layout());
        for (x, t, w) in cells {
            h.add(g.layout().encode(&[x, t]).expect("in range"), f64::from(w)).expect("positive");
        }
        let mut sum = 0.0;
        for x in 0..4 {
            for t in 0..3 {
                let p = h.prob_smoothed(g.layout().encode(&[x, t]).expect("in range"), alpha, 12)
                    .expect("valid pseudo-count");
                prop_assert!(p > 0.0);
                sum += p;
            }
        }
        prop_assert!((sum - 1.0).abs() < 1e-12);
    }

    #[test]
    fn cell_centres_map_back_to_their_cell(s in state()) {
        let g = grid();
        let k = g.cell(&s).expect("in range");
        prop_assert_eq!(g.cell(&g.centre(k)).expect("centre in range"), k);
        prop_assert_eq!(g.layout().encode(&g.layout().decode(k)).expect("fits"), k);
    }

    #[test]
    fn nine_d_keys_round_trip(x in -80.0..80.0f64, a in -10.0..10.0f64, sc in 0.0..5.0f64) {
        let g = DiscretizerBuilder::object_state(0.01, 36, 0.1).build().expect("valid grid");
        let s = [x, -x, x / 2.0, a, -a, 2.0 * a, sc, sc + 0.1, sc + 0.2];
        let k = g.cell(&s).expect("in key range");
        prop_assert_eq!(g.cell(&g.centre(k)).expect("centre in range"), k);
    }
}
