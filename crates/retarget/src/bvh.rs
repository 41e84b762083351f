//! A BVH (Biovision Hierarchy) reader.
//!
//! Grammar accepted (keywords ASCII case-insensitive, tokens separated by any ASCII
//! whitespace, CRLF and LF line ends mixed freely, an optional UTF-8 byte-order mark):
//!
//! ```text
//! HIERARCHY
//! ROOT <name> { OFFSET x y z  CHANNELS n <channel>{n}  (JOINT <name> { ... } | End Site { OFFSET x y z })* }
//! MOTION
//! Frames: <N>
//! Frame Time: <seconds>
//! <one line per frame, exactly as many numbers as channels declared>
//! ```
//!
//! Channels may come in any order and any subset of the six
//! `{X,Y,Z}{position,rotation}`, each at most once per joint. Every error names its 1-based
//! line. Sizes are bounded by [`ParseLimits`], and memory reserved for the motion block is
//! bounded by the input's length whatever `Frames:` declares, so a hostile header cannot
//! make the reader allocate without bound.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};

use crate::error::{Error, Result, snippet};

/// One BVH channel: a translation or a rotation (degrees in the file) about one axis of the
/// joint's parent-aligned frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Channel {
    /// Translation along x.
    Xposition,
    /// Translation along y.
    Yposition,
    /// Translation along z.
    Zposition,
    /// Rotation about x.
    Xrotation,
    /// Rotation about y.
    Yrotation,
    /// Rotation about z.
    Zrotation,
}

impl Channel {
    /// The axis, 0 = x, 1 = y, 2 = z.
    #[must_use]
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }

    /// Whether this is a rotation channel.
    #[must_use]
    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            Channel::Xrotation | Channel::Yrotation | Channel::Zrotation
        )
    }

    fn parse(token: &[u8]) -> Option<Self> {
        const NAMES: [(&[u8], Channel); 6] = [
            (b"xposition", Channel::Xposition),
            (b"yposition", Channel::Yposition),
            (b"zposition", Channel::Zposition),
            (b"xrotation", Channel::Xrotation),
            (b"yrotation", Channel::Yrotation),
            (b"zrotation", Channel::Zrotation),
        ];
        NAMES
            .iter()
            .find(|(n, _)| token.eq_ignore_ascii_case(n))
            .map(|&(_, c)| c)
    }
}

/// One joint of the hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    name: String,
    parent: Option<usize>,
    offset: Vector3<f64>,
    channels: Vec<Channel>,
    first_channel: usize,
    end_site: Option<Vector3<f64>>,
    line: usize,
}

impl Joint {
    /// The joint's name as written after `ROOT`/`JOINT`.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Index of the parent joint; `None` for the root. Parents always precede children.
    #[must_use]
    pub fn parent(&self) -> Option<usize> {
        self.parent
    }
    /// Offset from the parent joint, in the parent's frame (file units).
    #[must_use]
    pub fn offset(&self) -> Vector3<f64> {
        self.offset
    }
    /// The joint's channels in file order.
    #[must_use]
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }
    /// Index of this joint's first channel in a motion row.
    #[must_use]
    pub fn first_channel(&self) -> usize {
        self.first_channel
    }
    /// Offset of the `End Site`, if the joint has one.
    #[must_use]
    pub fn end_site(&self) -> Option<Vector3<f64>> {
        self.end_site
    }
    /// 1-based line of the joint's `ROOT`/`JOINT` statement.
    #[must_use]
    pub fn line(&self) -> usize {
        self.line
    }
}

/// The HIERARCHY section: joints in declaration order (= channel order of a motion row).
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    joints: Vec<Joint>,
    num_channels: usize,
    by_name: HashMap<String, usize>,
}

impl Skeleton {
    fn new(joints: Vec<Joint>, num_channels: usize) -> Self {
        let by_name = joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.clone(), i))
            .collect();
        Self {
            joints,
            num_channels,
            by_name,
        }
    }

    /// All joints; index 0 is the root.
    #[must_use]
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The number of joints.
    #[must_use]
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Whether the skeleton has no joints (never true for a parsed file).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Total channels of a motion row.
    #[must_use]
    pub fn num_channels(&self) -> usize {
        self.num_channels
    }

    /// The index of the joint called `name`.
    #[must_use]
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.by_name.get(name).copied()
    }

    /// Index of the joint called `name`, which configuration field `field` names.
    ///
    /// # Errors
    /// [`Error::UnknownJoint`] naming the field and the joint.
    pub fn require(&self, field: &str, name: &str) -> Result<usize> {
        self.joint_index(name).ok_or_else(|| Error::UnknownJoint {
            field: field.to_owned(),
            name: name.to_owned(),
        })
    }

    /// Whether `ancestor` lies on the path from `joint` to the root (a joint is its own
    /// ancestor).
    #[must_use]
    pub fn is_ancestor(&self, ancestor: usize, joint: usize) -> bool {
        let mut j = Some(joint);
        while let Some(i) = j {
            if i == ancestor {
                return true;
            }
            j = self.joints.get(i).and_then(|x| x.parent);
        }
        false
    }

    /// The joint's rotation relative to its parent for one motion row: the product of its
    /// rotation channels in file order (`Zrotation Yrotation Xrotation` → Rz·Ry·Rx), degrees
    /// converted to radians.
    ///
    /// `frame` must hold [`Self::num_channels`] values; missing values count as 0.
    #[must_use]
    pub fn local_rotation(&self, joint: usize, frame: &[f64]) -> Rotation3<f64> {
        let mut r = Rotation3::identity();
        if let Some(j) = self.joints.get(joint) {
            for (k, c) in j.channels.iter().enumerate() {
                if c.is_rotation() {
                    let deg = frame.get(j.first_channel + k).copied().unwrap_or(0.0);
                    r *= axis_rotation(c.axis(), deg.to_radians());
                }
            }
        }
        r
    }

    /// The joint's translation from its parent for one motion row: OFFSET plus its position
    /// channels.
    #[must_use]
    pub fn local_translation(&self, joint: usize, frame: &[f64]) -> Vector3<f64> {
        let Some(j) = self.joints.get(joint) else {
            return Vector3::zeros();
        };
        let mut t = j.offset;
        for (k, c) in j.channels.iter().enumerate() {
            if !c.is_rotation() {
                t[c.axis()] += frame.get(j.first_channel + k).copied().unwrap_or(0.0);
            }
        }
        t
    }

    /// Forward kinematics of one motion row into `pose` (allocation-free once `pose` is
    /// sized by [`Pose::new`]).
    ///
    /// Global rotation `G_j = G_parent · R_j`, global position
    /// `P_j = P_parent + G_parent · t_j` (BVH convention: translate, then rotate), all in the
    /// file's world frame and length units.
    ///
    /// # Errors
    /// [`Error::FrameLength`] if `frame` does not hold one value per channel,
    /// [`Error::NonFiniteInput`] if a value is NaN or infinite (both with `frame: 0`), and
    /// [`Error::InvalidParameter`] if `pose` was sized for another skeleton.
    pub fn forward_kinematics(&self, frame: &[f64], pose: &mut Pose) -> Result<()> {
        check_frame(frame, self.num_channels, 0)?;
        if pose.rotations.len() != self.joints.len() {
            return Err(Error::InvalidParameter {
                what: "pose",
                reason: format!(
                    "sized for {} joints, skeleton has {}",
                    pose.rotations.len(),
                    self.joints.len()
                ),
            });
        }
        for (i, j) in self.joints.iter().enumerate() {
            let r = self.local_rotation(i, frame);
            let t = self.local_translation(i, frame);
            let (g, p) = match j.parent {
                Some(pi) => {
                    let gp = pose.rotations[pi];
                    (gp * r, pose.positions[pi] + gp * t)
                }
                None => (r, Point3::from(t)),
            };
            pose.rotations[i] = g;
            pose.positions[i] = p;
        }
        Ok(())
    }
}

/// Check one streamed row: its length and that every value is finite.
pub(crate) fn check_frame(frame: &[f64], expected: usize, index: u64) -> Result<()> {
    if frame.len() != expected {
        return Err(Error::FrameLength {
            frame: index,
            expected,
            found: frame.len(),
        });
    }
    if let Some((i, &v)) = frame.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFiniteInput {
            frame: index,
            index: i,
            value: v,
        });
    }
    Ok(())
}

/// A rotation by `angle` radians about coordinate axis `axis` (0 = x, 1 = y, 2 = z).
#[must_use]
pub(crate) fn axis_rotation(axis: usize, angle: f64) -> Rotation3<f64> {
    let (s, c) = angle.sin_cos();
    let m = match axis {
        0 => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
        1 => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
        _ => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
    };
    Rotation3::from_matrix_unchecked(m)
}

/// Global joint rotations and positions of one frame (see [`Skeleton::forward_kinematics`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    rotations: Vec<Rotation3<f64>>,
    positions: Vec<Point3<f64>>,
}

impl Pose {
    /// A pose buffer sized for `skeleton`, every joint at the origin.
    #[must_use]
    pub fn new(skeleton: &Skeleton) -> Self {
        Self {
            rotations: vec![Rotation3::identity(); skeleton.len()],
            positions: vec![Point3::origin(); skeleton.len()],
        }
    }
    /// Global rotation of joint `j` (maps the joint's frame to the world frame).
    #[must_use]
    pub fn rotation(&self, j: usize) -> Option<&Rotation3<f64>> {
        self.rotations.get(j)
    }
    /// Global position of joint `j`.
    #[must_use]
    pub fn position(&self, j: usize) -> Option<Point3<f64>> {
        self.positions.get(j).copied()
    }
    /// Global position of joint `j`'s `End Site`, if it has one.
    #[must_use]
    pub fn end_site_position(&self, skeleton: &Skeleton, j: usize) -> Option<Point3<f64>> {
        let off = skeleton.joints().get(j)?.end_site()?;
        Some(self.positions.get(j)? + self.rotations.get(j)? * off)
    }
}

/// Size limits for [`Bvh::parse_with_limits`].
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `max_joints` | 1024 | joints in the hierarchy (CMU: 31) | ≥ 1 |
/// | `max_frames` | 10 000 000 | declared `Frames:` (23 h at 120 Hz) | ≥ 0 |
/// | `max_abs_value` | 1e9 | magnitude of any OFFSET or motion value | > 0 |
///
/// Channels are at most 6 per joint, so at most `6 · max_joints` per row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParseLimits {
    /// Most joints accepted.
    pub max_joints: usize,
    /// Most frames a file may declare.
    pub max_frames: u64,
    /// Largest magnitude of a number.
    pub max_abs_value: f64,
}

impl Default for ParseLimits {
    fn default() -> Self {
        Self {
            max_joints: 1024,
            max_frames: 10_000_000,
            max_abs_value: 1e9,
        }
    }
}

/// A parsed BVH file: the skeleton, the frame time and the motion rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    skeleton: Skeleton,
    frame_time: f64,
    num_frames: usize,
    motion: Vec<f64>,
}

impl Bvh {
    /// Parse BVH bytes with the default [`ParseLimits`].
    ///
    /// # Errors
    /// A line-numbered error ([`Error::line`]) for anything that is not a well-formed BVH
    /// file within the limits.
    pub fn parse(bytes: &[u8]) -> Result<Self> {
        Self::parse_with_limits(bytes, &ParseLimits::default())
    }

    /// Parse BVH bytes with explicit size limits.
    ///
    /// # Errors
    /// As [`Bvh::parse`].
    pub fn parse_with_limits(bytes: &[u8], limits: &ParseLimits) -> Result<Self> {
        Parser {
            cur: Cursor::new(bytes),
            limits,
        }
        .parse()
    }

    /// Read and parse a file; errors name the path ([`Error::File`]).
    ///
    /// # Errors
    /// [`Error::File`] wrapping the I/O or parse error.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let wrap = |e: Error| Error::File {
            path: path.to_path_buf(),
            source: Box::new(e),
        };
        let bytes = std::fs::read(path).map_err(|e| wrap(Error::Io(e)))?;
        Self::parse(&bytes).map_err(wrap)
    }

    /// The skeleton.
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }
    /// Seconds per frame (`Frame Time:`).
    #[must_use]
    pub fn frame_time(&self) -> f64 {
        self.frame_time
    }
    /// Frames per second, `1 / frame_time`.
    #[must_use]
    pub fn frame_rate(&self) -> f64 {
        1.0 / self.frame_time
    }
    /// The number of motion rows.
    #[must_use]
    pub fn num_frames(&self) -> usize {
        self.num_frames
    }
    /// Motion row `i` (one value per channel, file units: degrees and length units).
    #[must_use]
    pub fn frame(&self, i: usize) -> Option<&[f64]> {
        let c = self.skeleton.num_channels;
        self.motion.get(i * c..(i + 1) * c)
    }
    /// All motion rows in order.
    pub fn frames(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.motion.chunks_exact(self.skeleton.num_channels.max(1))
    }
}

/// A byte cursor that counts lines.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        let pos = if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
            3
        } else {
            0
        };
        Self {
            bytes,
            pos,
            line: 1,
        }
    }

    /// The next whitespace-separated token and its line.
    fn token(&mut self) -> Option<(&'a [u8], usize)> {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'\n' {
                self.line += 1;
            } else if !b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while let Some(&b) = self.bytes.get(self.pos) {
            if b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        (self.pos > start).then(|| (&self.bytes[start..self.pos], self.line))
    }

    /// The rest of the current line (without its `\n`), moving past the `\n`.
    fn rest_of_line(&mut self) -> Option<(&'a [u8], usize)> {
        if self.pos >= self.bytes.len() {
            return None;
        }
        let line = self.line;
        let rest = &self.bytes[self.pos..];
        let (text, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(n) => {
                self.line += 1;
                (&rest[..n], self.pos + n + 1)
            }
            None => (rest, self.bytes.len()),
        };
        self.pos = next;
        Some((text, line))
    }

    /// The line the cursor is on (the last line once the input is consumed).
    fn line(&self) -> usize {
        self.line
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }
}

#[derive(Clone, Copy)]
enum Open {
    Joint(usize),
    EndSite(usize),
}

struct Parser<'a, 'l> {
    cur: Cursor<'a>,
    limits: &'l ParseLimits,
}

impl<'a> Parser<'a, '_> {
    fn next(&mut self, context: &'static str) -> Result<(&'a [u8], usize)> {
        self.cur.token().ok_or(Error::Truncated {
            line: self.cur.line(),
            context,
        })
    }

    fn keyword(&mut self, kw: &'static str, context: &'static str) -> Result<usize> {
        let (tok, line) = self.next(context)?;
        if tok.eq_ignore_ascii_case(kw.as_bytes()) {
            Ok(line)
        } else {
            Err(Error::Syntax {
                line,
                expected: kw,
                found: snippet(tok),
            })
        }
    }

    fn number(&mut self, context: &'static str, index: usize) -> Result<f64> {
        let (tok, line) = self.next(context)?;
        parse_f64(tok, line, index, self.limits.max_abs_value)
    }

    fn integer(&mut self, context: &'static str) -> Result<(u64, usize)> {
        let (tok, line) = self.next(context)?;
        let n = std::str::from_utf8(tok)
            .ok()
            .and_then(|s| s.parse::<u64>().ok())
            .ok_or_else(|| Error::BadNumber {
                line,
                index: 0,
                token: snippet(tok),
            })?;
        Ok((n, line))
    }

    fn vector(&mut self, context: &'static str) -> Result<Vector3<f64>> {
        Ok(Vector3::new(
            self.number(context, 0)?,
            self.number(context, 1)?,
            self.number(context, 2)?,
        ))
    }

    fn parse(mut self) -> Result<Bvh> {
        match self.cur.token() {
            Some((t, _)) if t.eq_ignore_ascii_case(b"HIERARCHY") => {}
            Some((t, line)) => {
                return Err(Error::NotBvh {
                    line,
                    found: snippet(t),
                });
            }
            None => {
                return Err(Error::NotBvh {
                    line: self.cur.line(),
                    found: String::new(),
                });
            }
        }
        let (joints, num_channels) = self.hierarchy()?;
        self.keyword("MOTION", "the MOTION header")?;
        self.keyword("Frames:", "the MOTION header")?;
        let (declared, frames_line) = self.integer("the MOTION header")?;
        if declared > self.limits.max_frames {
            return Err(Error::TooLarge {
                line: frames_line,
                what: "frames",
                declared,
                limit: self.limits.max_frames,
            });
        }
        self.keyword("Frame", "the MOTION header")?;
        let time_line = self.keyword("Time:", "the MOTION header")?;
        let frame_time = self.number("the MOTION header", 0)?;
        if frame_time <= 0.0 {
            return Err(Error::BadFrameTime {
                line: time_line,
                value: frame_time,
            });
        }
        // Motion rows start on the line after the frame time.
        if let Some((rest, line)) = self.cur.rest_of_line()
            && let Some(tok) = rest.split(u8::is_ascii_whitespace).find(|t| !t.is_empty())
        {
            return Err(Error::Syntax {
                line,
                expected: "end of line after the frame time",
                found: snippet(tok),
            });
        }
        let motion = self.motion(num_channels, declared)?;
        let skeleton = Skeleton::new(joints, num_channels);
        let num_frames = motion.len().checked_div(num_channels).unwrap_or(0);
        Ok(Bvh {
            skeleton,
            frame_time,
            num_frames,
            motion,
        })
    }

    fn hierarchy(&mut self) -> Result<(Vec<Joint>, usize)> {
        const CTX: &str = "the HIERARCHY section";
        let root_line = self.keyword("ROOT", CTX)?;
        let mut joints: Vec<Joint> = Vec::new();
        let mut names: HashSet<&'a [u8]> = HashSet::new();
        let mut num_channels = 0usize;
        let mut offset_seen: Vec<bool> = Vec::new();
        let mut stack: Vec<Open> = Vec::new();
        self.new_joint(&mut joints, &mut names, None, root_line)?;
        offset_seen.push(false);
        stack.push(Open::Joint(0));
        while let Some(&top) = stack.last() {
            let (tok, line) = self.next(CTX)?;
            match top {
                Open::Joint(j) => {
                    if tok.eq_ignore_ascii_case(b"OFFSET") {
                        if offset_seen[j] {
                            return Err(Error::Syntax {
                                line,
                                expected: "one OFFSET per joint",
                                found: snippet(tok),
                            });
                        }
                        joints[j].offset = self.vector(CTX)?;
                        offset_seen[j] = true;
                    } else if tok.eq_ignore_ascii_case(b"CHANNELS") {
                        if !joints[j].channels.is_empty() {
                            return Err(Error::Syntax {
                                line,
                                expected: "one CHANNELS statement per joint",
                                found: snippet(tok),
                            });
                        }
                        let (n, nline) = self.integer(CTX)?;
                        if n > 6 {
                            return Err(Error::TooLarge {
                                line: nline,
                                what: "channels per joint",
                                declared: n,
                                limit: 6,
                            });
                        }
                        joints[j].first_channel = num_channels;
                        for _ in 0..n {
                            let (ct, cline) = self.next(CTX)?;
                            let c = Channel::parse(ct).ok_or_else(|| Error::BadChannel {
                                line: cline,
                                joint: joints[j].name.clone(),
                                reason: "unknown",
                                channel: snippet(ct),
                            })?;
                            if joints[j].channels.contains(&c) {
                                return Err(Error::BadChannel {
                                    line: cline,
                                    joint: joints[j].name.clone(),
                                    reason: "repeated",
                                    channel: snippet(ct),
                                });
                            }
                            joints[j].channels.push(c);
                        }
                        num_channels += joints[j].channels.len();
                    } else if tok.eq_ignore_ascii_case(b"JOINT") {
                        let child = self.new_joint(&mut joints, &mut names, Some(j), line)?;
                        offset_seen.push(false);
                        stack.push(Open::Joint(child));
                    } else if tok.eq_ignore_ascii_case(b"End") {
                        self.keyword("Site", CTX)?;
                        self.keyword("{", CTX)?;
                        if joints[j].end_site.is_some() {
                            return Err(Error::Syntax {
                                line,
                                expected: "one End Site per joint",
                                found: "End Site".into(),
                            });
                        }
                        stack.push(Open::EndSite(j));
                    } else if tok == b"}" {
                        if !offset_seen[j] {
                            return Err(Error::Syntax {
                                line,
                                expected: "OFFSET before the joint's closing brace",
                                found: "}".into(),
                            });
                        }
                        stack.pop();
                    } else {
                        return Err(Error::Syntax {
                            line,
                            expected: "OFFSET, CHANNELS, JOINT, End Site or }",
                            found: snippet(tok),
                        });
                    }
                }
                Open::EndSite(j) => {
                    if tok.eq_ignore_ascii_case(b"OFFSET") && joints[j].end_site.is_none() {
                        joints[j].end_site = Some(self.vector(CTX)?);
                    } else if tok == b"}" && joints[j].end_site.is_some() {
                        stack.pop();
                    } else {
                        return Err(Error::Syntax {
                            line,
                            expected: "End Site { OFFSET x y z }",
                            found: snippet(tok),
                        });
                    }
                }
            }
        }
        if num_channels == 0 {
            return Err(Error::Syntax {
                line: root_line,
                expected: "at least one channel in the hierarchy",
                found: "none".into(),
            });
        }
        Ok((joints, num_channels))
    }

    fn new_joint(
        &mut self,
        joints: &mut Vec<Joint>,
        names: &mut HashSet<&'a [u8]>,
        parent: Option<usize>,
        line: usize,
    ) -> Result<usize> {
        const CTX: &str = "a joint header";
        let (name, name_line) = self.next(CTX)?;
        if name == b"{" || name == b"}" {
            return Err(Error::Syntax {
                line: name_line,
                expected: "a joint name",
                found: snippet(name),
            });
        }
        let name_str = std::str::from_utf8(name).map_err(|_| Error::Syntax {
            line: name_line,
            expected: "a UTF-8 joint name",
            found: snippet(name),
        })?;
        if joints.len() >= self.limits.max_joints {
            return Err(Error::TooLarge {
                line,
                what: "joints",
                declared: joints.len() as u64 + 1,
                limit: self.limits.max_joints as u64,
            });
        }
        if !names.insert(name) {
            return Err(Error::DuplicateJoint {
                line: name_line,
                name: name_str.to_owned(),
            });
        }
        self.keyword("{", CTX)?;
        joints.push(Joint {
            name: name_str.to_owned(),
            parent,
            offset: Vector3::zeros(),
            channels: Vec::new(),
            first_channel: 0,
            end_site: None,
            line,
        });
        Ok(joints.len() - 1)
    }

    fn motion(&mut self, channels: usize, declared: u64) -> Result<Vec<f64>> {
        // Every value takes at least two bytes (a digit and a separator), so the input
        // length bounds what can be stored whatever the header declares.
        let by_bytes = self.cur.remaining() / 2 + 1;
        let by_header = usize::try_from(declared)
            .unwrap_or(usize::MAX)
            .saturating_mul(channels);
        let mut motion = Vec::with_capacity(by_header.min(by_bytes));
        let mut frame = 0usize;
        while let Some((text, line)) = self.cur.rest_of_line() {
            let mut tokens = text
                .split(u8::is_ascii_whitespace)
                .filter(|t| !t.is_empty())
                .peekable();
            if tokens.peek().is_none() {
                continue;
            }
            if frame as u64 >= declared {
                return Err(Error::ExtraFrames { line, declared });
            }
            let mut found = 0usize;
            for tok in tokens {
                if found < channels {
                    motion.push(parse_f64(tok, line, found, self.limits.max_abs_value)?);
                }
                found += 1;
            }
            if found != channels {
                return Err(Error::ChannelCount {
                    line,
                    frame,
                    expected: channels,
                    found,
                });
            }
            frame += 1;
        }
        if (frame as u64) < declared {
            return Err(Error::MissingFrames {
                line: self.cur.line(),
                declared,
                found: frame,
            });
        }
        Ok(motion)
    }
}

/// Exact fast path for plain decimals (`-12.3456`, the whole of a CMU motion block):
/// a mantissa below 2⁵³ and at most 22 fraction digits make `m / 10ᵏ` one correctly
/// rounded IEEE division of two exact values, i.e. the same result as `str::parse`
/// (Clinger 1990). Anything else (exponents, long mantissas, `nan`, junk) → `None`.
fn fast_decimal(tok: &[u8]) -> Option<f64> {
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let (neg, digits) = match tok.split_first()? {
        (b'-', rest) => (true, rest),
        (b'+', rest) => (false, rest),
        _ => (false, tok),
    };
    let mut m: u64 = 0;
    let mut n_digits = 0usize;
    let mut frac: Option<usize> = None;
    for &b in digits {
        match b {
            b'0'..=b'9' => {
                if n_digits >= 19 {
                    return None;
                }
                m = m * 10 + u64::from(b - b'0');
                if m != 0 {
                    n_digits += 1;
                }
                if let Some(f) = frac.as_mut() {
                    *f += 1;
                }
            }
            b'.' if frac.is_none() => frac = Some(0),
            _ => return None,
        }
    }
    let k = frac.unwrap_or(0);
    let has_digit = digits.iter().any(u8::is_ascii_digit);
    if !has_digit || m > (1 << 53) || k >= POW10.len() {
        return None;
    }
    #[allow(clippy::cast_precision_loss)] // reason: m ≤ 2⁵³ is exact in f64
    let v = m as f64 / POW10[k];
    Some(if neg { -v } else { v })
}

fn parse_f64(tok: &[u8], line: usize, index: usize, max_abs: f64) -> Result<f64> {
    let v = fast_decimal(tok)
        .or_else(|| {
            std::str::from_utf8(tok)
                .ok()
                .and_then(|s| s.parse::<f64>().ok())
        })
        .ok_or_else(|| Error::BadNumber {
            line,
            index,
            token: snippet(tok),
        })?;
    if !v.is_finite() {
        return Err(Error::NonFinite {
            line,
            index,
            token: snippet(tok),
        });
    }
    if v.abs() > max_abs {
        return Err(Error::ValueOutOfRange {
            line,
            index,
            value: v,
            limit: max_abs,
        });
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Two-joint file with every channel kind, LF line ends.
    pub(crate) const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 1 2 3\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n  JOINT Arm\n  {\n    OFFSET 0 0 10\n    CHANNELS 3 Xrotation Zrotation Yrotation\n    End Site\n    {\n      OFFSET 0 0 5\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: .5\n0 0 0 0 0 0 0 0 0\n1 2 3 90 0 0 0 90 0\n";

    #[test]
    fn fast_decimal_handles_the_plain_forms() {
        assert_eq!(fast_decimal(b"-9.7651"), Some(-9.7651));
        assert_eq!(fast_decimal(b".0083333"), Some(0.0083333));
        assert_eq!(fast_decimal(b"5."), Some(5.0));
        assert_eq!(fast_decimal(b"+0012.50"), Some(12.5));
        assert!(fast_decimal(b"-0.0000").is_some_and(|v| v == 0.0 && v.is_sign_negative()));
        for bad in [
            &b""[..],
            b"-",
            b".",
            b"1.2.3",
            b"1e5",
            b"nan",
            b"--1",
            b"1-",
        ] {
            assert_eq!(fast_decimal(bad), None, "{:?}", std::str::from_utf8(bad));
        }
        // Too many digits for the exact path: left to the standard parser.
        assert_eq!(fast_decimal(b"12345678901234567890"), None);
        assert_eq!(fast_decimal(b"0.00000000000000000000001"), None);
    }

    proptest::proptest! {
        #[test]
        fn fast_decimal_agrees_with_std(
            int in proptest::collection::vec(0u8..10, 0..12),
            frac in proptest::option::of(proptest::collection::vec(0u8..10, 0..14)),
            neg in proptest::bool::ANY,
        ) {
            let mut s = String::from(if neg { "-" } else { "" });
            s.extend(int.iter().map(|d| char::from(b'0' + d)));
            if let Some(f) = &frac {
                s.push('.');
                s.extend(f.iter().map(|d| char::from(b'0' + d)));
            }
            let want = s.parse::<f64>().ok();
            let got = fast_decimal(s.as_bytes());
            if let Some(g) = got {
                proptest::prop_assert_eq!(Some(g.to_bits()), want.map(f64::to_bits), "{}", s);
            }
        }
    }

    #[test]
    fn parses_small_file() {
        let b = Bvh::parse(SMALL.as_bytes()).unwrap();
        let s = b.skeleton();
        assert_eq!(s.len(), 2);
        assert_eq!(s.num_channels(), 9);
        assert_eq!(b.num_frames(), 2);
        assert_relative_eq!(b.frame_time(), 0.5);
        assert_eq!(s.joints()[1].parent(), Some(0));
        assert_eq!(s.joints()[1].first_channel(), 6);
        assert_eq!(
            s.joints()[1].channels(),
            &[Channel::Xrotation, Channel::Zrotation, Channel::Yrotation]
        );
        assert_eq!(s.joints()[1].end_site(), Some(Vector3::new(0.0, 0.0, 5.0)));
        assert_eq!(s.joint_index("Arm"), Some(1));
        assert_eq!(b.frame(1).unwrap()[3], 90.0);
        assert!(b.frame(2).is_none());
        assert_eq!(b.frames().count(), 2);
    }

    #[test]
    fn crlf_parses_like_lf() {
        let crlf = SMALL.replace('\n', "\r\n");
        assert_eq!(
            Bvh::parse(crlf.as_bytes()).unwrap(),
            Bvh::parse(SMALL.as_bytes()).unwrap()
        );
    }

    #[test]
    fn forward_kinematics_small() {
        let b = Bvh::parse(SMALL.as_bytes()).unwrap();
        let s = b.skeleton();
        let mut pose = Pose::new(s);
        s.forward_kinematics(b.frame(0).unwrap(), &mut pose)
            .unwrap();
        assert_relative_eq!(pose.position(1).unwrap(), Point3::new(1.0, 2.0, 13.0));
        // Frame 1: root translated by (1,2,3) and rotated 90° about z; the arm joint rotated
        // 90° about its z (channel order X Z Y: Rx(0)·Rz(90)·Ry(0)).
        s.forward_kinematics(b.frame(1).unwrap(), &mut pose)
            .unwrap();
        // Arm offset (0,0,10) is along z, which the root's Rz leaves unchanged.
        assert_relative_eq!(
            pose.position(1).unwrap(),
            Point3::new(2.0, 4.0, 16.0),
            epsilon = 1e-12
        );
        // End site (0,0,5) under Rz(90)·Rz(90) stays along z.
        assert_relative_eq!(
            pose.end_site_position(s, 1).unwrap(),
            Point3::new(2.0, 4.0, 21.0),
            epsilon = 1e-12
        );
        // Global rotation of the arm is Rz(180°): x axis maps to −x.
        let x = pose.rotation(1).unwrap() * Vector3::x();
        assert_relative_eq!(x, -Vector3::x(), epsilon = 1e-12);
    }

    #[test]
    fn rotation_order_follows_channel_order() {
        // Zrotation Yrotation Xrotation → Rz·Ry·Rx: x axis under Ry(90) then Rz(90).
        let f = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\n90 90 0\n";
        let b = Bvh::parse(f.as_bytes()).unwrap();
        let r = b.skeleton().local_rotation(0, b.frame(0).unwrap());
        // Ry(90)·x = −z; Rz(90)·(−z) = −z.
        assert_relative_eq!(r * Vector3::x(), -Vector3::z(), epsilon = 1e-12);
        // Ry(90)·y = y; Rz(90)·y = −x.
        assert_relative_eq!(r * Vector3::y(), -Vector3::x(), epsilon = 1e-12);
    }

    #[test]
    fn fk_rejects_bad_rows() {
        let b = Bvh::parse(SMALL.as_bytes()).unwrap();
        let mut pose = Pose::new(b.skeleton());
        let short = [0.0; 8];
        assert!(matches!(
            b.skeleton().forward_kinematics(&short, &mut pose),
            Err(Error::FrameLength {
                expected: 9,
                found: 8,
                ..
            })
        ));
        let mut nan = [0.0; 9];
        nan[4] = f64::NAN;
        assert!(matches!(
            b.skeleton().forward_kinematics(&nan, &mut pose),
            Err(Error::NonFiniteInput { index: 4, .. })
        ));
    }

    fn err(text: &str) -> Error {
        Bvh::parse(text.as_bytes()).unwrap_err()
    }

    #[test]
    fn header_errors_carry_lines() {
        assert!(matches!(err(""), Error::NotBvh { line: 1, .. }));
        assert!(matches!(
            err("\n\nPK\x03\x04"),
            Error::NotBvh { line: 3, .. }
        ));
        let e = err(&SMALL.replace("CHANNELS 3 Xrotation", "CHANNELS 3 Wrotation"));
        assert!(matches!(
            e,
            Error::BadChannel {
                line: 9,
                reason: "unknown",
                ..
            }
        ));
        let e = err(&SMALL.replace("Zrotation Yrotation\n", "Zrotation Zrotation\n"));
        assert!(matches!(
            e,
            Error::BadChannel {
                line: 9,
                reason: "repeated",
                ..
            }
        ));
        let e = err(&SMALL.replace("CHANNELS 3", "CHANNELS 99"));
        assert!(matches!(
            e,
            Error::TooLarge {
                line: 9,
                declared: 99,
                ..
            }
        ));
        let e = err(&SMALL.replace("JOINT Arm", "JOINT Hips"));
        assert!(matches!(e, Error::DuplicateJoint { line: 6, .. }));
        let e = err(&SMALL.replace("Frame Time: .5", "Frame Time: 0"));
        assert!(matches!(e, Error::BadFrameTime { line: 18, .. }));
        let e = err(&SMALL.replace("Frame Time: .5", "Frame Time: nan"));
        assert!(matches!(e, Error::NonFinite { line: 18, .. }));
        let e = err(&SMALL.replace("OFFSET 0 0 10", "OFFSET 0 zero 10"));
        assert!(matches!(
            e,
            Error::BadNumber {
                line: 8,
                index: 1,
                ..
            }
        ));
        let e = err(&SMALL.replace("OFFSET 0 0 10", "OFFSET 0 0 1e300"));
        assert!(matches!(e, Error::ValueOutOfRange { line: 8, .. }));
        let e = err(&SMALL.replace("  OFFSET 0 0 10\n", "\n"));
        assert!(matches!(e, Error::Syntax { line: 14, .. }));
    }

    #[test]
    fn motion_errors_carry_lines() {
        let e = err(&SMALL.replace("1 2 3 90 0 0 0 90 0", "1 2 3 90 0 0 0 90"));
        assert!(matches!(
            e,
            Error::ChannelCount {
                line: 20,
                frame: 1,
                expected: 9,
                found: 8
            }
        ));
        let e = err(&SMALL.replace("1 2 3 90 0 0 0 90 0", "1 2 3 90 0 inf 0 90 0"));
        assert!(matches!(
            e,
            Error::NonFinite {
                line: 20,
                index: 5,
                ..
            }
        ));
        let e = err(&SMALL.replace("1 2 3 90 0 0 0 90 0", "1 2 3 90 0 NaN 0 90 0"));
        assert!(matches!(
            e,
            Error::NonFinite {
                line: 20,
                index: 5,
                ..
            }
        ));
        let e = err(&SMALL.replace("Frames: 2", "Frames: 3"));
        assert!(matches!(
            e,
            Error::MissingFrames {
                declared: 3,
                found: 2,
                ..
            }
        ));
        let e = err(&SMALL.replace("Frames: 2", "Frames: 1"));
        assert!(matches!(
            e,
            Error::ExtraFrames {
                line: 20,
                declared: 1
            }
        ));
        let e = err(&SMALL.replace("Frame Time: .5", "Frame Time: .5 7"));
        assert!(matches!(e, Error::Syntax { line: 18, .. }));
    }

    #[test]
    fn truncation_anywhere_is_an_error_with_a_line() {
        let full = SMALL.as_bytes();
        // Cutting the final newline alone leaves a valid file.
        for cut in 0..full.len() - 1 {
            let e = Bvh::parse(&full[..cut]).unwrap_err();
            let line = e.line().expect("line number");
            let lines = full[..cut].iter().filter(|&&b| b == b'\n').count() + 1;
            assert!(
                line >= 1 && line <= lines,
                "cut {cut}: line {line} of {lines}: {e}"
            );
        }
        assert!(Bvh::parse(&full[..full.len() - 1]).is_ok());
    }

    #[test]
    fn absurd_frame_count_does_not_allocate_it() {
        let f = SMALL.replace("Frames: 2", "Frames: 9000000");
        // Passes the frame limit, then fails for missing frames without reserving
        // 9e6 × 9 values (the reservation is bounded by the input length).
        assert!(matches!(err(&f), Error::MissingFrames { .. }));
        let f = SMALL.replace("Frames: 2", "Frames: 18446744073709551615");
        assert!(matches!(err(&f), Error::TooLarge { what: "frames", .. }));
        let f = SMALL.replace("Frames: 2", "Frames: 99999999999999999999999");
        assert!(matches!(err(&f), Error::BadNumber { line: 17, .. }));
    }

    #[test]
    fn joint_limit_is_enforced() {
        let limits = ParseLimits {
            max_joints: 1,
            ..ParseLimits::default()
        };
        let e = Bvh::parse_with_limits(SMALL.as_bytes(), &limits).unwrap_err();
        assert!(matches!(
            e,
            Error::TooLarge {
                line: 6,
                what: "joints",
                ..
            }
        ));
    }

    #[test]
    fn deep_nesting_is_bounded_by_the_joint_limit() {
        let mut f = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n");
        for i in 0..2000 {
            f.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 0 0\n"));
        }
        assert!(matches!(err(&f), Error::TooLarge { what: "joints", .. }));
    }
}
