//! Model files: round trips, every kind of damage named with its file, and crash safety of
//! the save path (temp + fsync + rename: any kill point leaves the old or the new file).

mod common;

use std::fs;
use std::path::Path;

use common::{Gesture, Noise, Session, held, on_table};
use imitation::{Error, Event, FORMAT_VERSION, MAGIC, Mode, Model, temp_path};

/// A model with something in each database: two actions, a goal, two robot attempts.
fn model() -> Model {
    let mut s = Session::new(common::config_builder().build().unwrap());
    let mut noise = Noise::new(21);
    s.mode(Mode::Watch);
    for (i, kind) in [Gesture::OneHand, Gesture::TwoHands, Gesture::OneHand]
        .into_iter()
        .enumerate()
    {
        s.rest(10, on_table(0.0), &mut noise);
        s.demonstrate(kind, 50 + i, on_table(0.0), held(0.0), &mut noise);
    }
    s.event(Event::CaptureGoal {
        object: Some(held(0.0)),
    });
    s.mode(Mode::Imitate);
    s.attempt(on_table(0.0), |_| on_table(0.01));
    s.attempt(on_table(0.0), |_| held(0.01));
    let m = s.learner.into_model();
    assert_eq!(m.attempts().len(), 2);
    m
}

/// A file body with a valid header for `body`.
fn framed(version: &str, body: &[u8]) -> Vec<u8> {
    let mut out = format!(
        "{MAGIC} {version} crc32={:08x} len={}\n",
        crc32fast::hash(body),
        body.len()
    )
    .into_bytes();
    out.extend_from_slice(body);
    out
}

fn body_of(bytes: &[u8]) -> &[u8] {
    let nl = bytes.iter().position(|&b| b == b'\n').unwrap();
    &bytes[nl + 1..]
}

fn names_file(e: &Error, path: &Path) {
    let text = e.to_string();
    assert!(
        text.contains(&path.display().to_string()),
        "{text:?} should name {}",
        path.display()
    );
}

#[test]
fn save_load_round_trips_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.db");
    let m = model();
    m.save(&path).unwrap();
    let bytes = fs::read(&path).unwrap();
    assert_eq!(bytes, m.to_bytes().unwrap());
    assert!(bytes.starts_with(format!("{MAGIC} v{FORMAT_VERSION} crc32=").as_bytes()));
    let back = Model::load(&path).unwrap();
    assert_eq!(back, m);
    assert_eq!(back.to_bytes().unwrap(), bytes);
    // The loaded model decides exactly as the saved one.
    let goal = m.goal().unwrap().goal().clone();
    assert_eq!(
        back.selector().select(&on_table(0.0), &goal).unwrap(),
        m.selector().select(&on_table(0.0), &goal).unwrap()
    );
    // Overwriting leaves no temporary file behind.
    back.save(&path).unwrap();
    let left: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1);
}

#[test]
fn missing_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nope.db");
    let e = Model::load(&path).unwrap_err();
    assert!(matches!(&e, Error::Missing { path: p } if p == &path));
    names_file(&e, &path);
}

#[test]
fn truncation_is_detected_in_the_body_and_in_the_header() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.db");
    let bytes = model().to_bytes().unwrap();
    let body_len = body_of(&bytes).len() as u64;
    fs::write(&path, &bytes[..bytes.len() - 100]).unwrap();
    let e = Model::load(&path).unwrap_err();
    assert!(
        matches!(e, Error::Truncated { expected, found, .. } if expected == body_len && found == body_len - 100),
        "{e:?}"
    );
    names_file(&e, &path);
    for cut in [0, 5, 20] {
        fs::write(&path, &bytes[..cut]).unwrap();
        let e = Model::load(&path).unwrap_err();
        assert!(
            matches!(e, Error::TruncatedHeader { found, .. } if found == cut as u64),
            "{cut}: {e:?}"
        );
        names_file(&e, &path);
    }
}

#[test]
fn corruption_is_caught_by_the_checksum() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flip.db");
    let mut bytes = model().to_bytes().unwrap();
    // Flip one digit somewhere in the middle of the body: still valid JSON, wrong numbers.
    let n = bytes.len();
    let i = (n / 2..n).find(|&i| bytes[i].is_ascii_digit()).unwrap();
    bytes[i] = if bytes[i] == b'1' { b'2' } else { b'1' };
    fs::write(&path, &bytes).unwrap();
    let e = Model::load(&path).unwrap_err();
    assert!(
        matches!(e, Error::Corrupt { expected, found, .. } if expected != found),
        "{e:?}"
    );
    names_file(&e, &path);
}

/// A file of format v1 (before hand offsets, issue 14) loads, with no offsets: nothing is
/// adapted until the actions are demonstrated again.
#[test]
fn a_version_1_file_loads_without_hand_offsets() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("old.db");
    let m = model();
    let bytes = m.to_bytes().unwrap();
    // The v2 fields are the body's last two: cut them off.
    let body = std::str::from_utf8(body_of(&bytes)).unwrap();
    let cut = body.rfind(",\"offsets\":").unwrap();
    assert!(body[cut..].contains(",\"tracks\":"));
    let old = format!("{}}}", &body[..cut]).into_bytes();
    fs::write(&path, framed("v1", &old)).unwrap();
    let loaded = Model::load(&path).unwrap();
    assert!(loaded.offsets().is_empty());
    assert_eq!(loaded.actions(), m.actions());
    assert_eq!(loaded.summary(), m.summary());
}

#[test]
fn unknown_versions_and_foreign_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("future.db");
    let bytes = model().to_bytes().unwrap();
    fs::write(&path, framed("v3", body_of(&bytes))).unwrap();
    let e = Model::load(&path).unwrap_err();
    assert!(
        matches!(&e, Error::UnknownVersion { found, supported: 2, .. } if found == "v3"),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("\"v3\" is not supported (this build reads v1 to v2)"),
        "{e}"
    );
    names_file(&e, &path);

    fs::write(&path, b"{\"config\": {}}\n").unwrap();
    let e = Model::load(&path).unwrap_err();
    assert!(matches!(e, Error::NotAModel { .. }), "{e:?}");
    names_file(&e, &path);

    let header = format!("{MAGIC} v1 crc32=xyz len=3\nabc");
    fs::write(&path, header).unwrap();
    let e = Model::load(&path).unwrap_err();
    assert!(matches!(e, Error::BadHeader { .. }), "{e:?}");
    names_file(&e, &path);
}

#[test]
fn malformed_bodies_are_refused_even_with_a_valid_checksum() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.db");
    let bytes = model().to_bytes().unwrap();
    let body = std::str::from_utf8(body_of(&bytes)).unwrap().to_string();

    // Not JSON.
    fs::write(&path, framed("v1", b"{not json")).unwrap();
    let e = Model::load(&path).unwrap_err();
    assert!(matches!(e, Error::Malformed { .. }), "{e:?}");
    names_file(&e, &path);

    // JSON that breaks an invariant between the databases: demonstrations in an episode
    // after the model's current one.
    let m = Model::from_bytes(&bytes, &path).unwrap();
    assert!(m.episode() >= 1, "attempts reset the world");
    let broken = body.replace("\"episode\":0,", "\"episode\":99,");
    assert_ne!(broken, body);
    fs::write(&path, framed("v1", broken.as_bytes())).unwrap();
    let e = Model::load(&path).unwrap_err();
    assert!(
        matches!(&e, Error::Malformed { reason, .. } if reason.contains("inconsistent")),
        "{e:?}"
    );

    // A setting out of range inside the config (deserialisation re-validates it).
    let broken = body.replace("\"replay_rate_hz\":120.0", "\"replay_rate_hz\":0.0");
    assert_ne!(broken, body);
    fs::write(&path, framed("v1", broken.as_bytes())).unwrap();
    assert!(matches!(Model::load(&path), Err(Error::Malformed { .. })));

    // Bytes after the body.
    let mut long = bytes.clone();
    long.extend_from_slice(b"\n");
    fs::write(&path, long).unwrap();
    assert!(matches!(Model::load(&path), Err(Error::Malformed { .. })));
}

#[test]
fn a_torn_write_leaves_the_previous_model_loadable() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.db");
    let old = model();
    old.save(&path).unwrap();

    // The next save is killed after writing half of the new bytes to its temporary file,
    // before the rename: exactly what `save` leaves behind at that point.
    let mut new = old.clone();
    new.reset_world();
    let new_bytes = new.to_bytes().unwrap();
    let tmp = temp_path(&path);
    assert_eq!(
        tmp.parent(),
        path.parent(),
        "temp file in the target's directory"
    );
    fs::write(&tmp, &new_bytes[..new_bytes.len() / 2]).unwrap();

    // The target still holds the previous model, intact.
    assert_eq!(Model::load(&path).unwrap(), old);
    // The leftover is not a loadable model (it is torn) and is never read by `load`.
    assert!(Model::load(&tmp).is_err());

    // The next save goes through and replaces both.
    new.save(&path).unwrap();
    assert_eq!(Model::load(&path).unwrap(), new);
    assert!(
        !tmp.exists(),
        "the temporary file was renamed over the target"
    );
}

#[test]
fn a_failed_save_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no-such-dir").join("model.db");
    let e = model().save(&path).unwrap_err();
    assert!(matches!(e, Error::Io { op: "create", .. }), "{e:?}");
    assert!(!path.exists());
    // A directory where the file should be: the rename fails, the temp file is cleaned up.
    let target = dir.path().join("occupied");
    fs::create_dir(&target).unwrap();
    fs::write(target.join("x"), b"keep").unwrap();
    let e = model().save(&target).unwrap_err();
    assert!(matches!(e, Error::Io { op: "rename", .. }), "{e:?}");
    assert!(!temp_path(&target).exists());
    assert_eq!(fs::read(target.join("x")).unwrap(), b"keep");
}
