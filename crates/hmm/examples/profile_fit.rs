//! Fits the 30 push sequences 20 times: a fixed workload for `perf record`.
fn main() {
    let text = std::fs::read_to_string("tests/data/hmm/push90.csv").expect("csv");
    let all: Vec<hmm::Sequence> = hmm::dataset::parse_sequences_csv(&text)
        .expect("parse")
        .into_iter()
        .map(|(_, s)| s)
        .collect();
    let train: Vec<&hmm::Sequence> = all.iter().take(30).collect();
    for _ in 0..20 {
        std::hint::black_box(hmm::Hmm::fit(hmm::HmmConfig::default(), &train).expect("fit"));
    }
}
