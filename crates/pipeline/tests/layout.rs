//! The byte layout promised by MESSAGES.md, checked at compile time and against the document.

use core::mem::{align_of, offset_of, size_of};

use pipeline::{
    Decision, Event, Header, MocapFrame, ModelUpdate, RecognitionPosterior, RetargetedPose,
    RobotCommand, WorldState,
};
use pipeline::{LinkPose, ObjectPose, layout_markdown};

// A bridge in another language relies on these numbers: changing one is a breaking change.
const _: () = {
    assert!(size_of::<Header>() == 24);
    assert!(offset_of!(Header, capture_time_ns) == 0);
    assert!(offset_of!(Header, sequence) == 8);
    assert!(offset_of!(Header, source_id) == 16);
    assert!(size_of::<ObjectPose>() == 88);
    assert!(offset_of!(ObjectPose, pose) == 16);
    assert!(size_of::<LinkPose>() == 64);
    assert!(size_of::<MocapFrame>() == 1416);
    assert!(align_of::<MocapFrame>() == 8);
    assert!(offset_of!(MocapFrame, kind) == 24);
    assert!(offset_of!(MocapFrame, channel_count) == 28);
    assert!(offset_of!(MocapFrame, object_count) == 32);
    assert!(offset_of!(MocapFrame, flags) == 36);
    assert!(offset_of!(MocapFrame, channels) == 40);
    assert!(offset_of!(MocapFrame, objects) == 1064);
    assert!(size_of::<RetargetedPose>() == 104);
    assert!(offset_of!(RetargetedPose, joints) == 32);
    assert!(size_of::<RobotCommand>() == 216);
    assert!(offset_of!(RobotCommand, joints) == 40);
    assert!(offset_of!(RobotCommand, target) == 112);
    assert!(offset_of!(RobotCommand, pairs) == 200);
    assert!(size_of::<WorldState>() == 1408);
    assert!(offset_of!(WorldState, links) == 384);
    assert!(size_of::<Event>() == 120);
    assert!(offset_of!(Event, object) == 32);
    assert!(size_of::<RecognitionPosterior>() == 1328);
    assert!(offset_of!(RecognitionPosterior, log_posterior) == 304);
    assert!(size_of::<Decision>() == 2408);
    assert!(offset_of!(Decision, forward_model) == 296);
    assert!(offset_of!(Decision, log_prior) == 872);
    assert!(size_of::<ModelUpdate>() == 192);
};

#[test]
fn messages_md_tables_match_the_structs() {
    let doc = include_str!("../MESSAGES.md");
    let begin = "<!-- layout:begin -->\n";
    let start = doc.find(begin).expect("layout:begin marker") + begin.len();
    let end = doc.find("<!-- layout:end -->").expect("layout:end marker");
    let expected = layout_markdown();
    assert!(
        doc[start..end] == expected,
        "MESSAGES.md is stale; regenerate with `cargo run -p pipeline --example print_layout`:\n{expected}"
    );
}

#[test]
fn layout_tables_cover_every_byte_in_order() {
    for topic in pipeline::Topic::ALL {
        let mut next = 0;
        for f in topic.layout() {
            assert_eq!(f.offset, next, "{topic:?}.{} leaves a hole", f.name);
            next += f.size;
        }
        assert_eq!(next, topic.payload_size(), "{topic:?}");
    }
}

#[test]
fn byte_image_is_the_documented_little_endian_layout() {
    use pipeline::Wire;
    let f = MocapFrame::robot_joints(Header::new(0x0102_0304, 7, 0x1122_3344_5566_7788), [0.5; 9]);
    let b = f.to_bytes();
    assert_eq!(b.len(), 1416);
    assert_eq!(&b[0..8], &0x1122_3344_5566_7788_u64.to_le_bytes());
    assert_eq!(&b[8..16], &7_u64.to_le_bytes());
    assert_eq!(&b[16..20], &0x0102_0304_u32.to_le_bytes());
    assert_eq!(&b[24..28], &1_u32.to_le_bytes()); // kind = robot joints
    assert_eq!(&b[28..32], &9_u32.to_le_bytes());
    assert_eq!(&b[40..48], &0.5_f64.to_le_bytes());
    assert_eq!(MocapFrame::from_bytes(&b), Some(f));
}
