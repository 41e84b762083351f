//! Bad input (issue 5): truncated files, wrong channel counts, NaN values, non-BVH bytes and
//! absurd sizes give typed errors with line numbers, and a proptest over mutated copies of
//! the real clip never panics.
//!
//! Line numbers of the shipped clip: `JOINT LeftArm` 99, `MOTION` 185, `Frames:` 186,
//! `Frame Time:` 187, motion row k on line 188 + k.

mod common;

use common::{clip, clip_bytes, retargeter, urdf_limits};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use retarget::{Bvh, Error, MappingConfig, ParseLimits, Retargeter, TeacherFrame};

fn text() -> String {
    String::from_utf8(clip_bytes()).unwrap()
}

fn parse(s: &str) -> retarget::Result<Bvh> {
    Bvh::parse(s.as_bytes())
}

/// The error of a parse that must fail (without printing a 300 kB `Bvh` if it did not).
fn err(s: &str) -> Error {
    match parse(s) {
        Ok(_) => panic!("parsed without error"),
        Err(e) => e,
    }
}

/// Replace value `index` of 1-based line `n` (a motion row) by `value`.
fn set_value(s: &str, n: usize, index: usize, value: &str) -> String {
    edit_line(s, n, |l| {
        let mut v: Vec<&str> = l.split(' ').collect();
        v[index] = value;
        v.join(" ")
    })
}

/// Byte offset of the start of 1-based line `n`.
fn line_start(s: &str, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    s.match_indices('\n')
        .nth(n - 2)
        .map(|(i, _)| i + 1)
        .unwrap()
}

/// Replace 1-based line `n` (without its line end) by `f(line)`.
fn edit_line(s: &str, n: usize, f: impl Fn(&str) -> String) -> String {
    let a = line_start(s, n);
    let b = a + s[a..].find('\n').unwrap();
    let body = s[a..b].trim_end_matches('\r');
    let eol = &s[a + body.len()..b];
    format!("{}{}{}{}", &s[..a], f(body), eol, &s[b..])
}

#[test]
fn truncated_clip_is_an_error_naming_the_line() {
    let s = text();
    // Inside the hierarchy, right after "JOINT LeftA".
    let cut = line_start(&s, 99) + "\t\t\t\t\tJOINT LeftA".len();
    let e = err(&s[..cut]);
    assert!(matches!(e, Error::Truncated { line: 99, .. }), "{e}");
    // Right after the MOTION line.
    let e = err(&s[..line_start(&s, 186)]);
    assert!(matches!(e, Error::Truncated { line: 186, .. }), "{e}");
    // In the middle of motion row 200 (line 388): that row is short.
    let cut = line_start(&s, 388) + 100;
    let e = err(&s[..cut]);
    assert!(
        matches!(
            e,
            Error::ChannelCount {
                line: 388,
                frame: 200,
                expected: 96,
                ..
            }
        ),
        "{e}"
    );
    // After a complete row 200: rows 201..400 are missing.
    let e = err(&s[..line_start(&s, 389)]);
    assert!(
        matches!(
            e,
            Error::MissingFrames {
                line: 389,
                declared: 401,
                found: 201
            }
        ),
        "{e}"
    );
}

#[test]
fn wrong_channel_count_on_a_line_names_it() {
    let s = text();
    let short = edit_line(&s, 288, |l| l.rsplit_once(' ').unwrap().0.to_owned());
    let e = err(&short);
    assert!(
        matches!(
            e,
            Error::ChannelCount {
                line: 288,
                frame: 100,
                expected: 96,
                found: 95
            }
        ),
        "{e}"
    );
    let long = edit_line(&s, 288, |l| format!("{l} 1.0"));
    let e = err(&long);
    assert!(
        matches!(
            e,
            Error::ChannelCount {
                line: 288,
                found: 97,
                ..
            }
        ),
        "{e}"
    );
    // A row split over two lines is two wrong rows, reported at the first.
    let split = edit_line(&s, 300, |l| {
        let (a, b) = l.split_at(l.len() / 2);
        format!("{a}\n{b}")
    });
    assert!(matches!(err(&split), Error::ChannelCount { line: 300, .. }));
}

#[test]
fn nan_and_infinite_values_are_rejected_with_line_and_position() {
    let s = text();
    for bad in ["nan", "NaN", "-inf", "inf", "infinity", "+Infinity"] {
        let e = err(&set_value(&s, 238, 57, bad));
        assert!(
            matches!(
                e,
                Error::NonFinite {
                    line: 238,
                    index: 57,
                    ..
                }
            ),
            "{bad}: {e}"
        );
    }
    let t = edit_line(&s, 4, |_| "\tOFFSET 0.0 NaN 0.0".into());
    assert!(matches!(
        err(&t),
        Error::NonFinite {
            line: 4,
            index: 1,
            ..
        }
    ));
    let e = err(&set_value(&s, 238, 3, "-9.5x"));
    assert!(
        matches!(
            e,
            Error::BadNumber {
                line: 238,
                index: 3,
                ..
            }
        ),
        "{e}"
    );
    let e = err(&set_value(&s, 238, 0, "1e300"));
    assert!(
        matches!(
            e,
            Error::ValueOutOfRange {
                line: 238,
                index: 0,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn non_bvh_bytes_are_not_bvh() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let random: Vec<u8> = (0..4096).map(|_| rng.random()).collect();
    let inputs: [(&str, &[u8]); 6] = [
        ("empty", b""),
        ("png", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"),
        ("json", b"{\"format\": \"hoapimit-retarget-mapping\"}"),
        ("utf-16", b"\xff\xfeH\0I\0E\0R\0"),
        ("blank lines then text", b"\r\n\n\n  MOTION\nFrames: 1\n"),
        ("random", &random),
    ];
    for (name, bytes) in inputs {
        let e = Bvh::parse(bytes).unwrap_err();
        assert!(matches!(e, Error::NotBvh { .. }), "{name}: {e}");
        assert!(e.line().is_some(), "{name}");
    }
    let e = Bvh::parse(b"\n\n\nMOTION").unwrap_err();
    assert_eq!(e.line(), Some(4));
}

#[test]
fn absurd_declared_sizes_are_refused_or_cost_nothing() {
    let s = text();
    let t = s.replacen("Frames: 401", "Frames: 999999999999", 1);
    let e = err(&t);
    assert!(
        matches!(
            e,
            Error::TooLarge {
                line: 186,
                what: "frames",
                ..
            }
        ),
        "{e}"
    );
    // Under the limit but far beyond the data: fails once the data ends, having reserved
    // only what the input's length can hold (not 9.99e6 × 96 values = 7.7 GB).
    let t = s.replacen("Frames: 401", "Frames: 9999999", 1);
    let e = err(&t);
    assert!(
        matches!(
            e,
            Error::MissingFrames {
                declared: 9_999_999,
                found: 401,
                ..
            }
        ),
        "{e}"
    );
    let t = s.replacen("CHANNELS 6", "CHANNELS 4000000000", 1);
    let e = err(&t);
    assert!(
        matches!(
            e,
            Error::TooLarge {
                line: 5,
                what: "channels per joint",
                ..
            }
        ),
        "{e}"
    );
    let t = s.replacen("CHANNELS 6", "CHANNELS 99999999999999999999999", 1);
    assert!(matches!(err(&t), Error::BadNumber { line: 5, .. }));
    let limits = ParseLimits {
        max_joints: 30,
        ..ParseLimits::default()
    };
    let e = Bvh::parse_with_limits(s.as_bytes(), &limits).unwrap_err();
    assert!(
        matches!(
            e,
            Error::TooLarge {
                what: "joints",
                declared: 31,
                limit: 30,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn bad_streamed_frames_are_typed_errors_and_do_not_break_the_stream() {
    let bvh = clip();
    let mut r = retargeter(&bvh);
    let good = bvh.frame(10).unwrap().to_vec();
    r.step(TeacherFrame::Skeleton(&good)).unwrap();
    let e = r.step(TeacherFrame::Skeleton(&good[..95])).unwrap_err();
    assert!(matches!(
        e,
        Error::FrameLength {
            frame: 1,
            expected: 96,
            found: 95
        }
    ));
    let mut nan = good.clone();
    nan[60] = f64::NAN;
    let e = r.step(TeacherFrame::Skeleton(&nan)).unwrap_err();
    assert!(matches!(
        e,
        Error::NonFiniteInput {
            frame: 2,
            index: 60,
            ..
        }
    ));
    let p = r
        .step(TeacherFrame::Skeleton(bvh.frame(11).unwrap()))
        .unwrap();
    assert_eq!(p.frame, 3);
}

#[test]
fn mapping_that_does_not_fit_the_skeleton_names_the_field() {
    let bvh = clip();
    let json = retarget::CMU_CGSPEED_JSON;
    let c =
        MappingConfig::from_json_str(&json.replace("\"LeftForeArm\"", "\"LeftElbow\"")).unwrap();
    let e = Retargeter::for_skeleton(bvh.skeleton(), &c, urdf_limits()).unwrap_err();
    assert!(
        matches!(&e, Error::UnknownJoint { field, name } if field == "left_arm.forearm" && name == "LeftElbow"),
        "{e}"
    );
    let c = MappingConfig::from_json_str(
        &json.replace("\"pelvis\": \"Hips\"", "\"pelvis\": \"LeftHand\""),
    )
    .unwrap();
    let e = Retargeter::for_skeleton(bvh.skeleton(), &c, urdf_limits()).unwrap_err();
    assert!(
        matches!(&e, Error::NotDescendant { field, .. } if field == "waist.chest"),
        "{e}"
    );
    let c = MappingConfig::from_json_str(
        &json.replace("[0.0, -0.8660254037844386, 0.5]", "[1.0, 0.0, 0.0]"),
    )
    .unwrap();
    let e = Retargeter::for_skeleton(bvh.skeleton(), &c, urdf_limits()).unwrap_err();
    assert!(
        matches!(&e, Error::Config { field, .. } if field == "left_arm.elbow_flexion_axis"),
        "{e}"
    );
}

#[derive(Debug, Clone)]
enum Mutation {
    Flip(prop::sample::Index, u8),
    Insert(prop::sample::Index, Vec<u8>),
    Delete(prop::sample::Index, usize),
    Truncate(prop::sample::Index),
}

/// Bytes that BVH tokens are made of, plus anything.
fn bvh_ish_bytes() -> impl Strategy<Value = Vec<u8>> {
    let alphabet: &[u8] = b" \t\r\n{}-+.0123456789eEnaNifJOINTEndSiteROOTCHANNELS";
    prop::collection::vec(
        prop_oneof![3 => prop::sample::select(alphabet.to_vec()), 1 => any::<u8>()],
        1..8,
    )
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::Flip(i, b)),
        3 => (any::<prop::sample::Index>(), bvh_ish_bytes()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        2 => (any::<prop::sample::Index>(), 1usize..40).prop_map(|(i, n)| Mutation::Delete(i, n)),
        1 => any::<prop::sample::Index>().prop_map(Mutation::Truncate),
    ]
}

/// Apply a mutation; `header` biases the position into the first 6 kB (the hierarchy and
/// MOTION header, 2 % of the clip) where a mutation changes the most.
fn apply(bytes: &mut Vec<u8>, m: &Mutation, header: bool) {
    let span = if header {
        bytes.len().min(6000)
    } else {
        bytes.len()
    };
    if span == 0 {
        return;
    }
    match m {
        Mutation::Flip(i, b) => {
            let k = i.index(span);
            bytes[k] = *b;
        }
        Mutation::Insert(i, b) => {
            let k = i.index(span);
            bytes.splice(k..k, b.iter().copied());
        }
        Mutation::Delete(i, n) => {
            let k = i.index(span);
            let end = (k + n).min(bytes.len());
            bytes.drain(k..end);
        }
        Mutation::Truncate(i) => bytes.truncate(i.index(bytes.len())),
    }
}

proptest! {
    // 48 cases × (parse 305 kB + retarget ≤ 401 frames): a few seconds in CI.
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn mutated_clip_never_panics_and_errors_name_a_line(
        muts in prop::collection::vec((mutation(), any::<bool>()), 1..5)
    ) {
        let mut bytes = clip_bytes();
        for (m, header) in &muts {
            apply(&mut bytes, m, *header);
        }
        let lines = bytes.iter().filter(|&&b| b == b'\n').count() + 1;
        match Bvh::parse(&bytes) {
            Err(e) => {
                let line = e.line();
                prop_assert!(line.is_some(), "error without a line: {}", e);
                let line = line.unwrap_or(0);
                prop_assert!((1..=lines).contains(&line), "line {} of {}: {}", line, lines, e);
            }
            Ok(bvh) => {
                prop_assert!(bvh.frames().all(|f| f.iter().all(|v| v.is_finite())));
                // A mutation may rename a joint: then the mapping does not fit, a typed error.
                let config = MappingConfig::cmu_cgspeed().unwrap();
                if let Ok(mut r) = Retargeter::for_skeleton(bvh.skeleton(), &config, urdf_limits()) {
                    for f in bvh.frames() {
                        if let Ok(p) = r.step(TeacherFrame::Skeleton(f)) {
                            prop_assert!(r.limits().contains(&p.q));
                            prop_assert!(p.q.iter().all(|v| v.is_finite()));
                        }
                    }
                }
            }
        }
    }
}

proptest! {
    // Mutations that keep the file valid but put arbitrary angles (up to ±1e9°, the parse
    // limit, and the singular ±90°/180°) into the motion rows: the retargeter must give
    // finite, in-limit targets for every frame.
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]
    #[test]
    fn arbitrary_valid_angles_retarget_to_finite_in_limit_targets(
        edits in prop::collection::vec(
            (0usize..401, 0usize..96, prop_oneof![
                -1e9f64..1e9,
                -720.0f64..720.0,
                prop::sample::select(vec![90.0, -90.0, 180.0, -180.0, 0.0, 270.0]),
            ]),
            1..40,
        )
    ) {
        let bvh = clip();
        let mut rows: Vec<Vec<f64>> = bvh.frames().map(<[f64]>::to_vec).collect();
        for &(f, c, v) in &edits {
            rows[f][c] = v;
        }
        let mut r = retargeter(&bvh);
        for row in &rows {
            let p = r.step(TeacherFrame::Skeleton(row));
            prop_assert!(p.is_ok(), "{:?}", p.err());
            if let Ok(p) = p {
                prop_assert!(p.q.iter().chain(&p.human).all(|v| v.is_finite()));
                prop_assert!(r.limits().contains(&p.q));
            }
        }
    }
}
