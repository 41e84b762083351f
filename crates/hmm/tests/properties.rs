//! Invariants that must hold for any finite input.

use hmm::{
    CovarianceFloor, CovarianceType, GestureDatabase, GestureDbConfig, Hmm, HmmConfig, HmmError,
    Sequence, Topology,
};
use proptest::prelude::*;
use vocabulary::ActionId;

fn sequence(
    dim: usize,
    len: std::ops::Range<usize>,
    scale: f64,
) -> impl Strategy<Value = Sequence> {
    prop::collection::vec(prop::collection::vec(-1.0f64..1.0, dim), len).prop_map(move |frames| {
        let scaled: Vec<Vec<f64>> = frames
            .iter()
            .map(|f| f.iter().map(|v| v * scale).collect())
            .collect();
        Sequence::from_frames(&scaled).unwrap()
    })
}

fn configs() -> impl Strategy<Value = HmmConfig> {
    (
        1usize..8,
        prop_oneof![Just(CovarianceType::Full), Just(CovarianceType::Diagonal)],
        prop_oneof![Just(Topology::LeftToRight), Just(Topology::LeftToRightSkip)],
        prop_oneof![
            Just(CovarianceFloor::MinEigenvalue(1e-3)),
            Just(CovarianceFloor::Ridge(1e-3)),
            Just(CovarianceFloor::None)
        ],
    )
        .prop_map(|(n, c, t, f)| {
            HmmConfig::builder()
                .n_states(n)
                .covariance(c)
                .topology(t)
                .floor(f)
                .max_iterations(8)
                .build()
                .unwrap()
        })
}

fn check_model(h: &Hmm) -> Result<(), TestCaseError> {
    let n = h.n_states();
    let d = h.dim();
    prop_assert!(h.is_left_to_right());
    for i in 0..n {
        let row: f64 = (0..n).map(|j| h.transition(i, j)).sum();
        prop_assert!((row - 1.0).abs() < 1e-9, "row {i} sums to {row}");
        prop_assert!((0..n).all(|j| h.transition(i, j) >= 0.0));
    }
    for g in h.states() {
        prop_assert!(g.mean().iter().all(|v| v.is_finite()));
        let c = g.covariance();
        for a in 0..d {
            for b in 0..d {
                prop_assert!(c[a * d + b].is_finite());
                prop_assert_eq!(c[a * d + b], c[b * d + a]);
            }
        }
        // Constructing a Gaussian re-runs Cholesky: SPD or an error.
        prop_assert!(hmm::Gaussian::new(g.mean().to_vec(), c.to_vec(), g.kind(), 0).is_ok());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn training_never_yields_nan_or_non_spd(
        cfg in configs(),
        dim in 1usize..5,
        scale in prop_oneof![Just(1e-6), Just(1.0), Just(1e5)],
        seed_len in 2usize..40,
        n_seqs in 1usize..4,
    ) {
        let seqs: Vec<Sequence> = (0..n_seqs)
            .map(|k| {
                let frames: Vec<Vec<f64>> = (0..seed_len + k * 3)
                    .map(|t| (0..dim).map(|i| scale * ((t * (i + 2) + k) as f64 * 0.37).sin()).collect())
                    .collect();
                Sequence::from_frames(&frames).unwrap()
            })
            .collect();
        let refs: Vec<&Sequence> = seqs.iter().collect();
        let (h, rep) = Hmm::fit(cfg, &refs).unwrap();
        check_model(&h)?;
        prop_assert!(rep.log_likelihood.iter().all(|v| v.is_finite()));
        prop_assert!(rep.final_log_likelihood.is_finite());
        for s in &seqs {
            prop_assert!(h.log_likelihood(s).unwrap().is_finite());
            prop_assert!(h.viterbi(s).unwrap().log_prob.is_finite());
        }
    }

    #[test]
    fn constant_and_tiny_sequences_train_cleanly(
        cfg in configs(),
        value in -1e3f64..1e3,
        len in 1usize..12,
    ) {
        let cfg = HmmConfig::builder()
            .n_states(cfg.n_states())
            .covariance(cfg.covariance())
            .floor(cfg.floor())
            .min_sequence_len(1)
            .build()
            .unwrap();
        let s = Sequence::from_frames(&vec![[value, -value, 0.5]; len]).unwrap();
        let (h, _) = Hmm::fit(cfg, &[&s]).unwrap();
        check_model(&h)?;
        prop_assert!(h.log_likelihood(&s).unwrap().is_finite());
    }

    #[test]
    fn log_likelihoods_are_finite_for_any_finite_input(
        train in sequence(3, 10..40, 1.0),
        probe in sequence(3, 1..60, 1e4),
    ) {
        let (h, _) = Hmm::fit(HmmConfig::builder().n_states(4).build().unwrap(), &[&train]).unwrap();
        let f = h.log_likelihood(&probe).unwrap();
        let v = h.viterbi(&probe).unwrap();
        prop_assert!(f.is_finite() && v.log_prob.is_finite());
        prop_assert!(v.log_prob <= f + 1e-9 * f.abs().max(1.0), "Viterbi {} > forward {}", v.log_prob, f);
        prop_assert_eq!(v.states.len(), probe.len());
        prop_assert_eq!(v.states[0], 0);
        prop_assert!(v.states.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1));
    }

    #[test]
    fn posteriors_are_normalised(train in sequence(2, 10..30, 1.0), probe in sequence(2, 2..40, 2.0)) {
        let (h, _) = Hmm::fit(HmmConfig::builder().n_states(4).build().unwrap(), &[&train]).unwrap();
        let (gamma, ll) = h.posteriors(&probe).unwrap();
        prop_assert!(ll.is_finite());
        for row in gamma.chunks(4) {
            let s: f64 = row.iter().sum();
            prop_assert!((s - 1.0).abs() < 1e-9, "γ row sums to {}", s);
        }
        let mut rec = hmm::OnlineRecognizer::new([(ActionId(0), &h), (ActionId(1), &h)]).unwrap();
        for f in probe.frames() {
            rec.push(f).unwrap();
            let s: f64 = rec.posterior().iter().sum();
            prop_assert!((s - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn em_is_monotone_with_the_eigenvalue_floor(train in prop::collection::vec(sequence(3, 8..40, 1.0), 1..4)) {
        let refs: Vec<&Sequence> = train.iter().collect();
        let cfg = HmmConfig::builder().n_states(5).max_iterations(15).build().unwrap();
        let (_, rep) = Hmm::fit(cfg, &refs).unwrap();
        let mut hist = rep.log_likelihood.clone();
        hist.push(rep.final_log_likelihood);
        for w in hist.windows(2) {
            prop_assert!(w[1] >= w[0] - 1e-9 * w[0].abs().max(1.0), "{} → {}", w[0], w[1]);
        }
        prop_assert_eq!(rep.decreases, 0);
    }

    #[test]
    fn gesture_database_serde_round_trips(seqs in prop::collection::vec(sequence(2, 5..20, 1.0), 1..4)) {
        let cfg = GestureDbConfig::builder().hmm(HmmConfig::builder().n_states(3).build().unwrap()).build().unwrap();
        let mut db = GestureDatabase::new(cfg).unwrap();
        for s in seqs {
            db.observe(s).unwrap();
        }
        let json = serde_json::to_string(&db).unwrap();
        let back: GestureDatabase = serde_json::from_str(&json).unwrap();
        prop_assert_eq!(&back, &db);
        prop_assert_eq!(serde_json::to_string(&back).unwrap(), json);
    }
}

#[test]
fn bad_input_gives_typed_errors() {
    let cfg = HmmConfig::builder().n_states(3).build().unwrap();
    let a = Sequence::from_frames(&[[0.0, 1.0]; 5]).unwrap();
    let b = Sequence::from_frames(&[[0.0]; 5]).unwrap();
    let short = Sequence::from_frames(&[[0.0, 1.0]]).unwrap();
    assert!(matches!(Hmm::fit(cfg, &[]), Err(HmmError::NoSequences)));
    assert!(matches!(
        Hmm::fit(cfg, &[&a, &b]),
        Err(HmmError::DimensionMismatch {
            expected: 2,
            got: 1
        })
    ));
    assert!(matches!(
        Hmm::fit(cfg, &[&a, &short]),
        Err(HmmError::SequenceTooShort {
            sequence: 1,
            len: 1,
            min: 2
        })
    ));
    let (h, _) = Hmm::fit(cfg, &[&a]).unwrap();
    assert!(matches!(
        h.log_likelihood(&b),
        Err(HmmError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        h.viterbi(&b),
        Err(HmmError::DimensionMismatch { .. })
    ));
    let mut db =
        GestureDatabase::new(GestureDbConfig::builder().hmm(cfg).build().unwrap()).unwrap();
    db.observe(a.clone()).unwrap();
    assert!(matches!(
        db.observe(b),
        Err(HmmError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        db.observe(short),
        Err(HmmError::SequenceTooShort { .. })
    ));
    assert!(matches!(
        db.action(ActionId(42)),
        Err(HmmError::UnknownAction(ActionId(42)))
    ));
    assert!(
        GestureDbConfig::builder()
            .epsilon(f64::NAN)
            .build()
            .is_err()
    );
    // Edited files are refused on load: a duplicated id, a bad ε, a non-SPD covariance.
    let good = serde_json::to_string(&db).unwrap();
    assert!(
        serde_json::from_str::<GestureDatabase>(&good.replace("\"next_id\":1", "\"next_id\":0"))
            .is_err()
    );
    assert!(
        serde_json::from_str::<GestureDatabase>(
            &good.replace("\"epsilon\":0.0", "\"epsilon\":null")
        )
        .is_err()
    );
    assert!(serde_json::from_str::<GestureDatabase>(&good).is_ok());
    let json = serde_json::to_string(&db)
        .unwrap()
        .replacen("\"covars\":[[", "\"covars\":[[-", 1);
    assert!(serde_json::from_str::<GestureDatabase>(&json).is_err());
}

#[test]
fn warm_start_and_cap_keep_the_database_consistent() {
    let cfg = GestureDbConfig::builder()
        .hmm(HmmConfig::builder().n_states(3).build().unwrap())
        .retrain(hmm::Retrain::WarmStart { iterations: 3 })
        .max_sequences_per_action(Some(2))
        .build()
        .unwrap();
    let mut db = GestureDatabase::new(cfg).unwrap();
    let base: Vec<[f64; 1]> = (0..20).map(|t| [t as f64 / 20.0]).collect();
    for k in 0..4 {
        let f: Vec<[f64; 1]> = base.iter().map(|v| [v[0] + 0.001 * k as f64]).collect();
        db.observe(Sequence::from_frames(&f).unwrap()).unwrap();
    }
    assert_eq!(db.len(), 1);
    assert_eq!(db.actions()[0].sequences.len(), 2);
    assert_eq!(db.actions()[0].assigned, 4);
}

#[test]
fn thread_count_does_not_change_a_single_bit() {
    let seqs: Vec<Sequence> = (0..11)
        .map(|k| {
            let frames: Vec<[f64; 3]> = (0..40 + k)
                .map(|t| {
                    let x = t as f64 / (40 + k) as f64;
                    [
                        x.sin() + 0.01 * (k as f64 * 1.3 + t as f64).cos(),
                        x * x,
                        (3.0 * x).cos(),
                    ]
                })
                .collect();
            Sequence::from_frames(&frames).unwrap()
        })
        .collect();
    let refs: Vec<&Sequence> = seqs.iter().collect();
    let one = Hmm::fit(HmmConfig::builder().n_states(5).build().unwrap(), &refs).unwrap();
    let two = Hmm::fit(
        HmmConfig::builder().n_states(5).threads(2).build().unwrap(),
        &refs,
    )
    .unwrap();
    assert_eq!(one.0.transmat(), two.0.transmat());
    for (a, b) in one.0.states().iter().zip(two.0.states()) {
        assert_eq!(a.mean(), b.mean());
        assert_eq!(a.covariance(), b.covariance());
    }
    assert_eq!(one.1.log_likelihood, two.1.log_likelihood);
}
