//! The paper's per-frame action distribution P(a_t | O_1..O_t) (Fig. 1, "Action" database):
//! learn the push90 actions with the gesture database, then watch the posterior settle
//! frame by frame on held-out demonstrations.
//!
//! ```sh
//! cargo run --release --example online_recognition
//! ```

use anyhow::{Context, Result};
use hmm::{GestureDatabase, GestureDbConfig, dataset::parse_sequences_csv};

fn main() -> Result<()> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/hmm/push90.csv");
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?;
    let seqs = parse_sequences_csv(&text).with_context(|| path.to_string())?;
    // Train on the first 60 demonstrations, recognise the last 30 online.
    let (train, test) = seqs.split_at(60);
    let mut db = GestureDatabase::new(GestureDbConfig::default())?;
    for (_, s) in train {
        db.observe(s.clone())?;
    }
    println!(
        "{} actions learned from {} demonstrations",
        db.len(),
        train.len()
    );
    let mut rec = db.recognizer()?;
    for (id, s) in test.iter().take(6) {
        rec.reset();
        let mut settled_at = None;
        let mut last_best = None;
        print!("seq {id:>2}:");
        for (t, frame) in s.frames().enumerate() {
            rec.push(frame)?;
            let best = rec.best();
            if let (0, Some((a, p))) = (t % 20, best) {
                print!("  t={t:<3} a={a} P={p:.3}");
            }
            let b = best.map(|(a, _)| a);
            if b != last_best {
                settled_at = Some(t);
                last_best = b;
            }
        }
        let offline = db.classify(s)?.map(|(a, _)| a);
        println!(
            "\n        final {:?}, settled from frame {} of {}, offline classification {:?}",
            last_best,
            settled_at.unwrap_or(0),
            s.len(),
            offline
        );
    }
    Ok(())
}
