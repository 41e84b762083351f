//! Reading joint-angle datasets in the `seq,t,q0..qD-1` CSV layout of the reference vectors.

use crate::{HmmError, Result, Sequence};

/// Parses a CSV with header `seq,t,q0,…` (any number ≥ 1 of value columns). Rows of one
/// sequence must be contiguous with `t` = 0, 1, 2, … without gaps. Returns the sequences in
/// ascending `seq` order. Errors name the 1-based line.
pub fn parse_sequences_csv(text: &str) -> Result<Vec<(i64, Sequence)>> {
    let mut lines = text.lines().enumerate();
    let (_, header) = lines.next().ok_or(HmmError::Csv {
        line: 1,
        reason: "empty file".into(),
    })?;
    let cols: Vec<&str> = header
        .trim_start_matches('\u{feff}')
        .trim_end_matches('\r')
        .split(',')
        .map(str::trim)
        .collect();
    if cols.len() < 3 || cols[0] != "seq" || cols[1] != "t" {
        return Err(HmmError::Csv {
            line: 1,
            reason: format!(
                "expected a header `seq,t,q0,...`, found `{}`",
                header.trim_end()
            ),
        });
    }
    let dim = cols.len() - 2;
    let mut out: Vec<(i64, Sequence)> = Vec::new();
    let mut cur: Option<(i64, Vec<f64>, usize)> = None;
    let mut seen = std::collections::BTreeSet::new();
    let finish =
        |cur: Option<(i64, Vec<f64>, usize)>, out: &mut Vec<(i64, Sequence)>| -> Result<()> {
            if let Some((id, data, first_line)) = cur {
                let seq = Sequence::from_flat(dim, data).map_err(|e| HmmError::Csv {
                    line: first_line,
                    reason: format!("sequence {id}: {e}"),
                })?;
                out.push((id, seq));
            }
            Ok(())
        };
    for (i, raw) in lines {
        let line_no = i + 1;
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != cols.len() {
            return Err(HmmError::Csv {
                line: line_no,
                reason: format!("{} fields, the header has {}", fields.len(), cols.len()),
            });
        }
        let seq: i64 = fields[0].parse().map_err(|_| HmmError::Csv {
            line: line_no,
            reason: format!("`seq` is not an integer: `{}`", fields[0]),
        })?;
        let t: usize = fields[1].parse().map_err(|_| HmmError::Csv {
            line: line_no,
            reason: format!("`t` is not a frame index: `{}`", fields[1]),
        })?;
        let new_seq = cur.as_ref().is_none_or(|(id, _, _)| *id != seq);
        if new_seq {
            finish(cur.take(), &mut out)?;
            if !seen.insert(seq) {
                return Err(HmmError::Csv {
                    line: line_no,
                    reason: format!("sequence {seq} appears again after other sequences"),
                });
            }
            cur = Some((seq, Vec::new(), line_no));
        }
        let Some((_, data, _)) = cur.as_mut() else {
            continue;
        };
        let expected_t = data.len() / dim;
        if t != expected_t {
            return Err(HmmError::Csv {
                line: line_no,
                reason: format!("sequence {seq}: frame index {t}, expected {expected_t}"),
            });
        }
        for (k, f) in fields[2..].iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| HmmError::Csv {
                line: line_no,
                reason: format!("column `{}` is not a number: `{f}`", cols[k + 2]),
            })?;
            if !v.is_finite() || v.abs() > crate::MAX_ABS_VALUE {
                return Err(HmmError::Csv {
                    line: line_no,
                    reason: format!(
                        "column `{}` holds a non-finite or absurd value `{f}`",
                        cols[k + 2]
                    ),
                });
            }
            data.push(v);
        }
    }
    finish(cur.take(), &mut out)?;
    if out.is_empty() {
        return Err(HmmError::Csv {
            line: 2,
            reason: "no data rows".into(),
        });
    }
    out.sort_by_key(|(id, _)| *id);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_sorts_by_seq() {
        let csv = "seq,t,q0,q1\n5,0,1,2\n5,1,3,4\n2,0,0.5,0.5\r\n";
        let s = parse_sequences_csv(csv).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].0, 2);
        assert_eq!(s[1].1.len(), 2);
        assert_eq!(s[1].1.frame(1), &[3.0, 4.0]);
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            ("", 1),
            ("a,b,c\n", 1),
            ("seq,t,q0\n0,0,1\n0,2,1\n", 3),
            ("seq,t,q0\n0,0,1\n0,1\n", 3),
            ("seq,t,q0\n0,0,nan\n", 2),
            ("seq,t,q0\n0,0,abc\n", 2),
            ("seq,t,q0\n0,0,1\n1,0,1\n0,1,1\n", 4),
            ("seq,t,q0\nx,0,1\n", 2),
            ("seq,t,q0\n", 2),
        ];
        for (csv, line) in cases {
            match parse_sequences_csv(csv) {
                Err(HmmError::Csv { line: l, .. }) => assert_eq!(l, line, "{csv:?}"),
                other => panic!("{csv:?}: {other:?}"),
            }
        }
    }
}
