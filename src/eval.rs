//! Scoring found clusters against ground-truth labels, and the confidence interval of a
//! success rate.

use std::collections::BTreeMap;

use serde::Serialize;

/// How well found actions match true labels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(crate) struct Agreement {
    /// Items whose found action is matched to their true label by the best one-to-one
    /// matching of found actions to labels.
    pub(crate) labelled_correctly: usize,
    /// Items scored.
    pub(crate) total: usize,
    /// Fraction of items in the majority label of their found action.
    pub(crate) purity: f64,
    /// The matching: found action → true label.
    pub(crate) matching: BTreeMap<u32, i64>,
    /// Counts: found action → (true label → items).
    pub(crate) contingency: BTreeMap<u32, BTreeMap<i64, usize>>,
}

/// Scores `found` (item → action) against `truth` (item → label). Items missing from
/// `truth` are ignored. The best one-to-one matching maximises the number of items whose
/// action maps to their label (exact over label subsets up to 16 labels, greedy beyond).
pub(crate) fn agreement<K: Ord>(found: &BTreeMap<K, u32>, truth: &BTreeMap<K, i64>) -> Agreement {
    let mut contingency: BTreeMap<u32, BTreeMap<i64, usize>> = BTreeMap::new();
    let mut total = 0;
    for (k, a) in found {
        if let Some(l) = truth.get(k) {
            *contingency.entry(*a).or_default().entry(*l).or_default() += 1;
            total += 1;
        }
    }
    let purity = if total == 0 {
        0.0
    } else {
        contingency
            .values()
            .map(|m| m.values().copied().max().unwrap_or(0))
            .sum::<usize>() as f64
            / total as f64
    };
    let labels: Vec<i64> = {
        let mut l: Vec<i64> = contingency
            .values()
            .flat_map(|m| m.keys().copied())
            .collect();
        l.sort_unstable();
        l.dedup();
        l
    };
    let actions: Vec<u32> = contingency.keys().copied().collect();
    let count = |a: u32, l: i64| {
        contingency
            .get(&a)
            .and_then(|m| m.get(&l))
            .copied()
            .unwrap_or(0)
    };
    let mut matching = BTreeMap::new();
    let labelled_correctly = if labels.len() <= 16 {
        // dp over (actions processed, set of labels used).
        let full = 1usize << labels.len();
        let mut dp = vec![vec![None::<(usize, Option<usize>)>; full]; actions.len() + 1];
        dp[0][0] = Some((0, None));
        for (ai, &a) in actions.iter().enumerate() {
            for mask in 0..full {
                let Some((v, _)) = dp[ai][mask] else { continue };
                // Leave action `a` unmatched.
                if dp[ai + 1][mask].is_none_or(|(w, _)| v > w) {
                    dp[ai + 1][mask] = Some((v, None));
                }
                for (li, &l) in labels.iter().enumerate() {
                    if mask & (1 << li) != 0 {
                        continue;
                    }
                    let nv = v + count(a, l);
                    let nm = mask | (1 << li);
                    if dp[ai + 1][nm].is_none_or(|(w, _)| nv > w) {
                        dp[ai + 1][nm] = Some((nv, Some(li)));
                    }
                }
            }
        }
        let (mut mask, best) = (0..full)
            .filter_map(|m| dp[actions.len()][m].map(|(v, _)| (m, v)))
            .max_by_key(|&(m, v)| (v, std::cmp::Reverse(m)))
            .unwrap_or((0, 0));
        for ai in (0..actions.len()).rev() {
            if let Some((_, Some(li))) = dp[ai + 1][mask] {
                matching.insert(actions[ai], labels[li]);
                mask &= !(1 << li);
            }
        }
        best
    } else {
        let mut pairs: Vec<(usize, u32, i64)> = actions
            .iter()
            .flat_map(|&a| labels.iter().map(move |&l| (a, l)))
            .map(|(a, l)| (count(a, l), a, l))
            .collect();
        pairs.sort_by(|x, y| y.cmp(x));
        let mut used_l = std::collections::BTreeSet::new();
        let mut total = 0;
        for (c, a, l) in pairs {
            if !matching.contains_key(&a) && !used_l.contains(&l) {
                matching.insert(a, l);
                used_l.insert(l);
                total += c;
            }
        }
        total
    };
    Agreement {
        labelled_correctly,
        total,
        purity,
        matching,
        contingency,
    }
}

/// The 95 % Wilson score interval `[low, high]` of a share of `k` successes in `n` trials
/// (Wilson 1927; unlike the normal approximation it stays inside [0, 1] and is honest for
/// small `n` and shares near 0 or 1). `None` for no trials.
pub(crate) fn wilson95(k: usize, n: usize) -> Option<[f64; 2]> {
    if n == 0 {
        return None;
    }
    let z = 1.959_963_984_540_054;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    Some([(centre - half).max(0.0), (centre + half).min(1.0)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_clustering_under_renaming_scores_all() {
        let found: BTreeMap<i64, u32> = [(0, 5), (1, 5), (2, 7), (3, 9)].into();
        let truth: BTreeMap<i64, i64> = [(0, 0), (1, 0), (2, 1), (3, 2)].into();
        let a = agreement(&found, &truth);
        assert_eq!(a.labelled_correctly, 4);
        assert_eq!(a.purity, 1.0);
        assert_eq!(a.matching[&5], 0);
    }

    #[test]
    fn split_and_merged_clusters_lose_exactly_the_unmatched_items() {
        // Label 0 split over actions 0 and 1; labels 1 and 2 merged into action 2.
        let found: BTreeMap<i64, u32> = [(0, 0), (1, 0), (2, 1), (3, 2), (4, 2), (5, 2)].into();
        let truth: BTreeMap<i64, i64> = [(0, 0), (1, 0), (2, 0), (3, 1), (4, 1), (5, 2)].into();
        let a = agreement(&found, &truth);
        // Best: 0→0 (2), 2→1 (2), 1 unmatched or →2 (0) → 4 correct.
        assert_eq!(a.labelled_correctly, 4);
        assert_eq!(a.total, 6);
        assert!((a.purity - 5.0 / 6.0).abs() < 1e-12);
    }

    /// Against values computed independently (the formula in Python's floats): 12 of 64
    /// gives 11.06–29.97 %, 10 of 10 gives 72.25–100 %.
    #[test]
    fn the_wilson_interval() {
        let [lo, hi] = wilson95(12, 64).unwrap();
        assert!(
            (lo - 0.110_646).abs() < 1e-6 && (hi - 0.299_744).abs() < 1e-6,
            "{lo} {hi}"
        );
        assert_eq!(wilson95(0, 0), None);
        let [lo, hi] = wilson95(10, 10).unwrap();
        assert!(
            (hi - 1.0).abs() < 1e-12 && (lo - 0.722_467).abs() < 1e-6,
            "{lo} {hi}"
        );
    }
}
