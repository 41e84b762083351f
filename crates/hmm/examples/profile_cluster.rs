//! Clusters push90 with the hmmlearn settings, as `hoapimit cluster push90.csv --hmmlearn`
//! does (1395 sequence-fits): a fixed workload for `perf record`. Optional argument: the
//! E-step thread count.
use hmm::{GestureDatabase, GestureDbConfig, HmmConfig};

fn main() -> Result<(), hmm::HmmError> {
    let threads: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let text = std::fs::read_to_string("tests/data/hmm/push90.csv").expect("csv");
    let seqs = hmm::dataset::parse_sequences_csv(&text)?;
    let base = HmmConfig::hmmlearn_cluster();
    let hmm_cfg = HmmConfig::builder()
        .n_states(base.n_states())
        .floor(base.floor())
        .max_iterations(base.max_iterations())
        .threads(threads)
        .build()?;
    let mut db = GestureDatabase::new(GestureDbConfig::builder().hmm(hmm_cfg).build()?)?;
    let mut own = 0.0;
    for (_, seq) in &seqs {
        let a = db.observe(seq.clone())?;
        own += db.action(a.action)?.hmm.log_likelihood_per_frame(seq)?;
    }
    println!("{} actions, Σ own ll/frame {own:.9}", db.len());
    Ok(())
}
