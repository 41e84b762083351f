//! Cross-checks against the hmmlearn 0.3.3 reference vectors (`tests/data/hmm/`, copied from
//! `shared/vectors/hmm/`; see its README for how they were made and the tolerance rule).

use hmm::{
    CovarianceFloor, GestureDatabase, GestureDbConfig, Hmm, HmmConfig, Sequence,
    dataset::parse_sequences_csv,
};
use serde_json::Value;
use std::collections::BTreeMap;
use std::sync::OnceLock;
use vocabulary::ActionId;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/hmm");

struct Data {
    reference: Value,
    seqs: BTreeMap<i64, Sequence>,
    labels: BTreeMap<i64, i64>,
}

fn data() -> &'static Data {
    static D: OnceLock<Data> = OnceLock::new();
    D.get_or_init(|| {
        let csv = std::fs::read_to_string(format!("{DATA}/push90.csv")).expect("push90.csv");
        let seqs = parse_sequences_csv(&csv)
            .expect("parse push90")
            .into_iter()
            .collect();
        let labels = std::fs::read_to_string(format!("{DATA}/push90.labels.csv"))
            .expect("labels")
            .lines()
            .skip(1)
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let (a, b) = l.trim().split_once(',').expect("seq,action");
                (a.parse().expect("seq"), b.parse().expect("action"))
            })
            .collect();
        let reference = serde_json::from_str(
            &std::fs::read_to_string(format!("{DATA}/reference.json")).expect("reference.json"),
        )
        .expect("json");
        Data {
            reference,
            seqs,
            labels,
        }
    })
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}
fn vec1(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(f).collect()
}
fn vec2(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("array").iter().map(vec1).collect()
}
fn covars(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|m| vec2(m).concat())
        .collect()
}

/// `|a − b| ≤ rtol · max(|b|, s)`, returning the worst `|a − b| / max(|b|, s)`.
fn worst(a: &[f64], b: &[f64], s: impl Fn(usize) -> f64) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| (x - y).abs() / y.abs().max(s(i)))
        .fold(0.0, f64::max)
}

/// Compares a model with a reference parameter block; returns (transmat, means, covars) worst.
fn compare(h: &Hmm, r: &Value) -> (f64, f64, f64) {
    let d = h.dim();
    assert_eq!(vec1(&r["startprob"])[0], 1.0);
    let t = worst(h.transmat(), &vec2(&r["transmat"]).concat(), |_| 1.0);
    let means: Vec<f64> = h.states().iter().flat_map(|g| g.mean().to_vec()).collect();
    let m = worst(&means, &vec2(&r["means"]).concat(), |_| 1.0);
    let rc = covars(&r["covars"]);
    let mut c: f64 = 0.0;
    for (g, rcov) in h.states().iter().zip(&rc) {
        let scale =
            |idx: usize| (rcov[(idx / d) * d + idx / d] * rcov[(idx % d) * d + idx % d]).sqrt();
        c = c.max(worst(g.covariance(), rcov, scale));
    }
    (t, m, c)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn action_seqs(a: &Value) -> Vec<&'static Sequence> {
    let d = data();
    a["seqs"]
        .as_array()
        .expect("seqs")
        .iter()
        .map(|s| &d.seqs[&s.as_i64().expect("id")])
        .collect()
}

fn ml() -> HmmConfig {
    HmmConfig::maximum_likelihood()
}

#[test]
fn dataset_parses_to_the_documented_shape() {
    let d = data();
    assert_eq!(d.seqs.len(), 90);
    assert_eq!(d.seqs.values().map(Sequence::len).sum::<usize>(), 11245);
    assert!(d.seqs.values().all(|s| s.dim() == 9));
    assert_eq!(d.labels.len(), 90);
}

#[test]
fn segment_init_matches_hmmlearn() {
    for a in data().reference["actions"].as_array().unwrap() {
        let seqs = action_seqs(a);
        let h = Hmm::init_segment(ml(), &seqs).unwrap();
        let (t, m, c) = compare(&h, &a["init"]);
        assert!(
            t == 0.0 && m < 1e-9 && c < 1e-9,
            "init action {}: {t:e} {m:e} {c:e}",
            a["action"]
        );
        let ll: f64 = seqs.iter().map(|s| h.log_likelihood(s).unwrap()).sum();
        assert!(
            rel(ll, f(&a["init"]["loglik"])) < 1e-9,
            "{ll} vs {}",
            a["init"]["loglik"]
        );
    }
}

#[test]
fn forward_under_init_models_matches_hmmlearn() {
    let r = &data().reference;
    let models: Vec<Hmm> = r["actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| Hmm::init_segment(ml(), &action_seqs(a)).unwrap())
        .collect();
    let mut worst_rel: f64 = 0.0;
    for ps in r["scores"]["per_seq"].as_array().unwrap() {
        let s = &data().seqs[&ps["seq"].as_i64().unwrap()];
        for (h, expected) in models.iter().zip(vec1(&ps["forward_init"])) {
            worst_rel = worst_rel.max(rel(h.log_likelihood(s).unwrap(), expected));
        }
    }
    assert!(
        worst_rel < 1e-9,
        "forward_init worst relative error {worst_rel:e}"
    );
}

#[test]
fn one_baum_welch_iteration_matches_hmmlearn() {
    for a in data().reference["actions"].as_array().unwrap() {
        let seqs = action_seqs(a);
        let mut h = Hmm::init_segment(ml(), &seqs).unwrap();
        let rep = h.train(&seqs, 1).unwrap();
        let (t, m, c) = compare(&h, &a["em1"]);
        eprintln!(
            "em1 action {}: transmat {t:.1e} means {m:.1e} covars {c:.1e}",
            a["action"]
        );
        assert!(
            t < 1e-9 && m < 1e-9 && c < 1e-8,
            "em1 action {}: {t:e} {m:e} {c:e}",
            a["action"]
        );
        assert!(rel(rep.log_likelihood[0], f(&a["em1"]["loglik_before"])) < 1e-9);
        assert!(rel(rep.final_log_likelihood, f(&a["em1"]["loglik_after"])) < 1e-9);
        assert!(h.is_left_to_right());
    }
}

#[test]
fn twenty_iterations_match_hmmlearn_history_and_parameters() {
    for a in data().reference["actions"].as_array().unwrap() {
        let seqs = action_seqs(a);
        let (h, rep) = Hmm::fit(ml(), &seqs).unwrap();
        assert_eq!(rep.iterations, 20);
        let (t, m, c) = compare(&h, &a["em20"]);
        eprintln!(
            "em20 action {}: transmat {t:.1e} means {m:.1e} covars {c:.1e}",
            a["action"]
        );
        assert!(
            t < 1e-8 && m < 1e-8 && c < 1e-7,
            "em20 action {}: {t:e} {m:e} {c:e}",
            a["action"]
        );
        let hist = vec1(&a["em20"]["loglik_history"]);
        let w = worst(&rep.log_likelihood, &hist, |_| 0.0);
        assert!(w < 1e-9, "history {w:e}");
        assert!(rel(rep.final_log_likelihood, f(&a["em20"]["loglik_after"])) < 1e-9);
        assert_eq!(rep.decreases, 0, "plain ML EM must not decrease");
        assert!(h.is_left_to_right());
        assert_eq!(h.transition(9, 9), 1.0);
    }
}

fn reference_models() -> Vec<Hmm> {
    data().reference["actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            let e = &a["em20"];
            Hmm::from_parameters(
                ml(),
                &vec2(&e["transmat"]),
                &vec2(&e["means"]),
                &covars(&e["covars"]),
            )
            .unwrap()
        })
        .collect()
}

#[test]
fn forward_and_viterbi_on_reference_models_match_hmmlearn() {
    let models = reference_models();
    let (mut wf, mut wv): (f64, f64) = (0.0, 0.0);
    let mut paths = 0;
    for ps in data().reference["scores"]["per_seq"].as_array().unwrap() {
        let s = &data().seqs[&ps["seq"].as_i64().unwrap()];
        let fwd = vec1(&ps["forward"]);
        let vit = vec1(&ps["viterbi_logprob"]);
        for (m, h) in models.iter().enumerate() {
            wf = wf.max(rel(h.log_likelihood(s).unwrap(), fwd[m]));
            let path = h.viterbi(s).unwrap();
            wv = wv.max(rel(path.log_prob, vit[m]));
            let rle: Vec<(usize, usize)> = ps["viterbi_rle"][m]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| {
                    (
                        p[0].as_u64().unwrap() as usize,
                        p[1].as_u64().unwrap() as usize,
                    )
                })
                .collect();
            assert_eq!(path.run_lengths(), rle, "seq {} model {m}", ps["seq"]);
            paths += 1;
        }
    }
    assert_eq!(paths, 270);
    eprintln!("reference models: forward {wf:.1e}, viterbi {wv:.1e}");
    assert!(wf < 1e-10 && wv < 1e-10, "forward {wf:e}, viterbi {wv:e}");
}

fn ascending() -> Vec<(i64, Sequence)> {
    data().seqs.iter().map(|(k, v)| (*k, v.clone())).collect()
}

/// The best one-to-one matching of found actions to true labels is the identity up to
/// renaming iff every found action holds one label only and every label one action.
fn assert_exact_recovery(assign: &BTreeMap<i64, ActionId>) {
    let labels = &data().labels;
    let mut map: BTreeMap<ActionId, i64> = BTreeMap::new();
    let mut inv: BTreeMap<i64, ActionId> = BTreeMap::new();
    for (seq, a) in assign {
        let l = labels[seq];
        assert_eq!(*map.entry(*a).or_insert(l), l, "action {a} mixes labels");
        assert_eq!(
            *inv.entry(l).or_insert(*a),
            *a,
            "label {l} split over actions"
        );
    }
    assert_eq!(map.len(), 3);
}

#[test]
fn cluster_reproduces_the_hmmlearn_run_step_by_step() {
    let reference: Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{DATA}/cluster_push90_eps0.json")).unwrap(),
    )
    .unwrap();
    let cfg = GestureDbConfig::builder()
        .hmm(HmmConfig::hmmlearn_cluster())
        .build()
        .unwrap();
    let mut db = GestureDatabase::new(cfg).unwrap();
    let mut assign = BTreeMap::new();
    let mut worst_ll: f64 = 0.0;
    for ((id, s), step) in ascending()
        .into_iter()
        .zip(reference["steps"].as_array().unwrap())
    {
        assert_eq!(step["seq"].as_i64().unwrap(), id);
        let a = db.observe(s).unwrap();
        assert_eq!(a.created, step["decision"] == "new", "seq {id}");
        assert_eq!(
            u64::from(a.action.0),
            step["cluster"].as_u64().unwrap(),
            "seq {id}"
        );
        for (got, want) in a.scores.iter().zip(vec1(&step["per_frame_ll"])) {
            worst_ll = worst_ll.max(rel(got.1, want));
        }
        assign.insert(id, a.action);
    }
    eprintln!("cluster per-frame LL worst {worst_ll:.1e}");
    assert!(
        worst_ll < 1e-6,
        "per-frame LL worst relative error {worst_ll:e}"
    );
    assert_eq!(db.len(), 3);
    assert_exact_recovery(&assign);
    for (action, m) in db
        .actions()
        .iter()
        .zip(reference["models"].as_array().unwrap())
    {
        let (t, mm, c) = compare(&action.hmm, m);
        eprintln!(
            "cluster model {}: transmat {t:.1e} means {mm:.1e} covars {c:.1e}",
            action.id
        );
        assert!(
            t < 1e-6 && mm < 1e-6 && c < 1e-6,
            "final model {}: {t:e} {mm:e} {c:e}",
            action.id
        );
    }
}

#[test]
fn default_gesture_database_finds_the_three_push_actions() {
    for criterion in [hmm::ScoreCriterion::Forward, hmm::ScoreCriterion::Viterbi] {
        let cfg = GestureDbConfig::builder()
            .criterion(criterion)
            .build()
            .unwrap();
        assert!(matches!(
            cfg.hmm().floor(),
            CovarianceFloor::MinEigenvalue(_)
        ));
        let mut db = GestureDatabase::new(cfg).unwrap();
        let mut assign = BTreeMap::new();
        for (id, s) in ascending() {
            let a = db.observe(s).unwrap();
            assert_eq!(
                a.fit.decreases, 0,
                "seq {id}: EM with the eigenvalue floor must be monotone"
            );
            assign.insert(id, a.action);
        }
        assert_eq!(db.len(), 3, "{criterion:?}");
        assert_exact_recovery(&assign);
    }
}
