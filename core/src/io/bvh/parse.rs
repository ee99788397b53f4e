//! BVH reader: any channel count and order per joint, position channels on any joint, End Site,
//! CRLF/tabs, names with spaces or colons, a root with no channels.

use glam::{Quat, Vec3};

use super::number::scan_number;
use crate::{
    math::Transform,
    motion::{Clip, JointTrack, Timeline, shared_tracks},
    par::{Parallel, Serial},
    skeleton::{RawJoint, RawSkeleton, Skeleton},
};

/// A BVH syntax or content error with the 1-based line it was found on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct BvhError {
    /// 1-based line number (0 when the problem is the end of the file).
    pub line: usize,
    /// What was expected or wrong.
    pub message: String,
}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, BvhError> {
    Err(BvhError { line, message: message.into() })
}

/// One channel of a joint, in file order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// `Xposition`, `Yposition`, `Zposition` (axis 0, 1, 2).
    Position(u8),
    /// `Xrotation`, `Yrotation`, `Zrotation` (axis 0, 1, 2), degrees.
    Rotation(u8),
}

impl Channel {
    fn parse(s: &str) -> Option<Self> {
        let lower = s.to_ascii_lowercase();
        let axis = match lower.as_bytes().first()? {
            b'x' => 0,
            b'y' => 1,
            b'z' => 2,
            _ => return None,
        };
        match &lower[1..] {
            "position" => Some(Self::Position(axis)),
            "rotation" => Some(Self::Rotation(axis)),
            _ => None,
        }
    }
}

/// The parsed file: a validated skeleton, its channels, and the motion (if any frames).
#[derive(Debug, Clone)]
pub struct BvhFile {
    /// The hierarchy with OFFSETs as rest translations.
    pub skeleton: Skeleton,
    /// Channels of every skeleton joint, in file order.
    pub channels: Vec<Vec<Channel>>,
    /// Seconds per frame as written in the file.
    pub frame_time: f32,
    /// The motion; `None` when the file has zero frames.
    pub clip: Option<Clip>,
    /// Non-fatal problems.
    pub warnings: Vec<String>,
}

/// Lines with their 1-based numbers, split on `\n` (a trailing `\r` is whitespace).
struct Lines<'a> {
    rest: &'a str,
    line: usize,
}

impl<'a> Lines<'a> {
    fn next_nonempty(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if self.rest.is_empty() {
                return None;
            }
            let (l, r) = match self.rest.find('\n') {
                Some(i) => (&self.rest[..i], &self.rest[i + 1..]),
                None => (self.rest, ""),
            };
            self.rest = r;
            self.line += 1;
            if !l.trim().is_empty() {
                return Some((self.line, l));
            }
        }
    }
}

/// Largest frame count accepted, to keep hostile headers from allocating without bound.
const MAX_FRAMES: usize = 50_000_000;

/// Parses BVH text. `clip_name` names the resulting clip.
pub fn parse(bytes: &[u8], clip_name: &str) -> Result<BvhFile, BvhError> {
    parse_on(&Serial, bytes, clip_name)
}

/// [`parse`] with the frame lines read in runs, as pieces of `par`; the file read is the same.
pub fn parse_on(par: &dyn Parallel, bytes: &[u8], clip_name: &str) -> Result<BvhFile, BvhError> {
    let text = as_text(bytes);
    let mut lines = Lines { rest: &text, line: 0 };
    let (BvhFile { skeleton, channels, frame_time, mut warnings, .. }, frames) = read_header(&mut lines)?;
    let stride: usize = channels.iter().map(Vec::len).sum();
    // Room for no more rows than the file's size could hold (a hostile header cannot reserve more).
    let cap = frames.min(bytes.len() / 2 / stride.max(1) + 1);
    let builder = match read_frames_in_runs(par, lines.rest, frames, (&skeleton, &channels, stride)) {
        Some(b) => b,
        None => {
            let mut builder = ClipBuilder::new(&skeleton, &channels, cap);
            read_frames(&mut lines, frames, stride, &mut builder, &mut warnings)?;
            builder
        }
    };
    let clip = if frames == 0 {
        None
    } else {
        Some(builder.finish(&skeleton, frame_time, clip_name).map_err(|m| BvhError { line: 0, message: m })?)
    };
    Ok(BvhFile { skeleton, channels, frame_time, clip, warnings })
}

/// The hierarchy and the motion header of BVH text (everything up to `Frame Time:`, the frame
/// lines after it are not read): the file with no clip, and the number of frames it declares.
pub fn parse_header(bytes: &[u8]) -> Result<(BvhFile, usize), BvhError> {
    read_header(&mut Lines { rest: &as_text(bytes), line: 0 })
}

/// Valid UTF-8 (the usual case) borrowed after the fast check; anything else read lossily.
fn as_text(bytes: &[u8]) -> std::borrow::Cow<'_, str> {
    match std::str::from_utf8(bytes) {
        Ok(t) => std::borrow::Cow::Borrowed(t),
        Err(_) => String::from_utf8_lossy(bytes),
    }
}

/// `HIERARCHY` to `Frame Time:`: the file with no clip, and the number of frames it declares.
fn read_header(lines: &mut Lines<'_>) -> Result<(BvhFile, usize), BvhError> {
    let mut warnings = Vec::new();
    expect_hierarchy(lines)?;
    let hierarchy = read_hierarchy(lines, &mut warnings)?;
    let (skeleton, channels) = order_skeleton(hierarchy)?;
    let (frames, frame_time) = read_motion_header(lines)?;
    Ok((BvhFile { skeleton, channels, frame_time, clip: None, warnings }, frames))
}

/// A clip of only some frames of a file: `rows` are (frame index, its line), in increasing
/// order, keyed at their own times; between them it interpolates as the whole clip would between
/// the same two frames.
pub fn sparse_clip(file: &BvhFile, rows: &[(usize, &str)], name: &str) -> Result<Clip, BvhError> {
    let stride: usize = file.channels.iter().map(Vec::len).sum();
    let mut builder = ClipBuilder::new(&file.skeleton, &file.channels, rows.len());
    let mut row = vec![0.0; stride];
    let mut times = Vec::with_capacity(rows.len());
    for &(f, line) in rows {
        read_frame_line(line, 0, f + 1, &mut row)?;
        builder.push(&row);
        times.push(f as f32 * file.frame_time);
    }
    builder.finish_at(&file.skeleton, times, file.frame_time, name).map_err(|m| BvhError { line: 0, message: m })
}

/// The first non-empty line must be `HIERARCHY` (a byte-order mark before it is allowed).
fn expect_hierarchy(lines: &mut Lines<'_>) -> Result<(), BvhError> {
    let Some((l, first)) = lines.next_nonempty() else {
        return err(0, "the file is empty (expected HIERARCHY)");
    };
    let first = first.trim().trim_start_matches('\u{feff}');
    if !first.eq_ignore_ascii_case("HIERARCHY") {
        return err(l, format!("expected HIERARCHY, found {:?}", truncate(first)));
    }
    Ok(())
}

/// The HIERARCHY section as read so far: joints in file order with their channels, and the
/// blocks still open.
#[derive(Default)]
struct Hierarchy {
    raw: RawSkeleton,
    /// Channels of each raw joint.
    channels: Vec<Vec<Channel>>,
    /// Stack of open blocks: Some(joint) or None for an End Site.
    stack: Vec<Option<usize>>,
    /// Joint (or End Site) declared but its '{' not yet seen.
    pending: Option<Option<usize>>,
    saw_root: bool,
}

/// Reads the HIERARCHY section up to and including its `MOTION` line (tokens: JOINT/ROOT names
/// take the rest of their line).
fn read_hierarchy(lines: &mut Lines<'_>, warnings: &mut Vec<String>) -> Result<Hierarchy, BvhError> {
    let mut h = Hierarchy::default();
    let motion_line = loop {
        let Some((l, line)) = lines.next_nonempty() else {
            return err(lines.line, "the file ends inside the HIERARCHY section (expected MOTION)");
        };
        let mut toks = line.split_ascii_whitespace().peekable();
        let Some(kw) = toks.next() else { continue };
        match kw.to_ascii_uppercase().as_str() {
            "ROOT" | "JOINT" => h.joint(l, kw, toks)?,
            "END" => h.end_site(l, line)?,
            "{" => h.open(l)?,
            "}" => h.close(l, toks.peek().is_some())?,
            "OFFSET" => h.offset(l, toks, warnings)?,
            "CHANNELS" => h.channels(l, toks)?,
            "MOTION" => {
                if !h.stack.is_empty() || h.pending.is_some() {
                    return err(l, "MOTION before every joint was closed with '}'");
                }
                break l;
            }
            other => {
                return err(
                    l,
                    format!(
                        "expected ROOT, JOINT, End Site, OFFSET, CHANNELS, '{{', '}}' or MOTION, found {:?}",
                        truncate(other)
                    ),
                );
            }
        }
    };
    if !h.saw_root {
        return err(motion_line, "no ROOT joint before MOTION");
    }
    Ok(h)
}

impl Hierarchy {
    /// `ROOT name` or `JOINT name`, optionally followed by `{` on the same line.
    fn joint<'a>(&mut self, l: usize, kw: &str, toks: impl Iterator<Item = &'a str>) -> Result<(), BvhError> {
        if self.pending.is_some() {
            return err(l, "expected '{' after the joint name");
        }
        let is_root = kw.eq_ignore_ascii_case("ROOT");
        let mut parts: Vec<&str> = toks.collect();
        let opens = parts.last() == Some(&"{");
        if opens {
            parts.pop();
        }
        let name = parts.join(" ");
        if name.is_empty() {
            return err(l, format!("{kw} without a name"));
        }
        let parent = if is_root {
            if !self.stack.is_empty() {
                return err(l, "ROOT inside another joint");
            }
            self.saw_root = true;
            None
        } else {
            match self.stack.last() {
                Some(Some(p)) => Some(*p),
                Some(None) => return err(l, "JOINT inside an End Site"),
                None => return err(l, "JOINT outside any ROOT"),
            }
        };
        self.raw.joints.push(RawJoint::new(name, parent, Transform::IDENTITY));
        self.channels.push(Vec::new());
        let j = self.raw.joints.len() - 1;
        if opens {
            self.stack.push(Some(j));
        } else {
            self.pending = Some(Some(j));
        }
        Ok(())
    }

    /// `End Site`, optionally followed by `{` on the same line.
    fn end_site(&mut self, l: usize, line: &str) -> Result<(), BvhError> {
        if self.pending.is_some() {
            return err(l, "expected '{' after the joint name");
        }
        if !matches!(self.stack.last(), Some(Some(_))) {
            return err(l, "End Site outside a joint");
        }
        let opens = line.trim_end().ends_with('{');
        if opens {
            self.stack.push(None);
        } else {
            self.pending = Some(None);
        }
        Ok(())
    }

    /// `{` on its own line, opening the block just declared.
    fn open(&mut self, l: usize) -> Result<(), BvhError> {
        match self.pending.take() {
            Some(b) => self.stack.push(b),
            None => return err(l, "unexpected '{'"),
        }
        Ok(())
    }

    /// `}`; `more` says whether text follows it on the line.
    fn close(&mut self, l: usize, more: bool) -> Result<(), BvhError> {
        if self.pending.is_some() {
            return err(l, "unexpected '}' (expected '{')");
        }
        if self.stack.pop().is_none() {
            return err(l, "unexpected '}' (no open joint)");
        }
        if more {
            return err(l, "unexpected text after '}'");
        }
        Ok(())
    }

    /// `OFFSET x y z`: the joint's rest translation, or its End Site (the first one is kept).
    fn offset<'a>(
        &mut self,
        l: usize,
        toks: impl Iterator<Item = &'a str>,
        warnings: &mut Vec<String>,
    ) -> Result<(), BvhError> {
        if self.pending.is_some() {
            return err(l, "expected '{' before OFFSET");
        }
        let v = parse_vec3(toks, l, "OFFSET")?;
        match self.stack.last() {
            Some(Some(j)) => self.raw.joints[*j].rest.translation = v,
            Some(None) => {
                let Some(Some(j)) = self.stack.iter().rev().nth(1) else {
                    return err(l, "End Site outside a joint");
                };
                let joint = &mut self.raw.joints[*j];
                if joint.end_site.is_some() {
                    warnings.push(format!("line {l}: joint {:?} has several End Sites; the first is kept", joint.name));
                } else {
                    joint.end_site = Some(v);
                }
            }
            None => return err(l, "OFFSET outside a joint"),
        }
        Ok(())
    }

    /// `CHANNELS n name...`: the open joint's channels, once per joint.
    fn channels<'a>(&mut self, l: usize, mut toks: impl Iterator<Item = &'a str>) -> Result<(), BvhError> {
        let Some(Some(j)) = self.stack.last().copied() else {
            return err(l, "CHANNELS outside a joint");
        };
        let Some(n) = toks.next() else { return err(l, "CHANNELS without a count") };
        let Ok(n) = n.parse::<usize>() else {
            return err(l, format!("CHANNELS count {:?} is not a number", truncate(n)));
        };
        let list: Vec<&str> = toks.collect();
        if list.len() != n {
            return err(l, format!("CHANNELS says {n} channels but lists {}", list.len()));
        }
        let mut parsed = Vec::with_capacity(n);
        for c in list {
            let Some(ch) = Channel::parse(c) else {
                return err(l, format!("unknown channel {:?}", truncate(c)));
            };
            if parsed.contains(&ch) {
                return err(l, format!("channel {c} listed twice"));
            }
            parsed.push(ch);
        }
        if !self.channels[j].is_empty() {
            return err(l, "a second CHANNELS line for the same joint");
        }
        self.channels[j] = parsed;
        Ok(())
    }
}

/// The validated skeleton and the channels in its joint order.
fn order_skeleton(h: Hierarchy) -> Result<(Skeleton, Vec<Vec<Channel>>), BvhError> {
    let (skeleton, new_index) = Skeleton::from_raw(&h.raw).map_err(|e| BvhError { line: 0, message: e.to_string() })?;
    let mut ordered_channels = vec![Vec::new(); skeleton.len()];
    for (old, ch) in h.channels.into_iter().enumerate() {
        ordered_channels[new_index[old]] = ch;
    }
    Ok((skeleton, ordered_channels))
}

/// The `Frames:` and `Frame Time:` lines after MOTION (frame count capped at [`MAX_FRAMES`]).
fn read_motion_header(lines: &mut Lines<'_>) -> Result<(usize, f32), BvhError> {
    let (l, line) = lines
        .next_nonempty()
        .ok_or(BvhError { line: lines.line, message: "the file ends after MOTION (expected Frames:)".into() })?;
    let frames = header_value(line, "frames", l)?;
    let frames: usize = match frames.parse::<usize>() {
        Ok(f) if f <= MAX_FRAMES => f,
        Ok(f) => return err(l, format!("Frames: {f} is more than the {MAX_FRAMES} supported")),
        Err(_) => return err(l, format!("Frames: {:?} is not a whole number", truncate(frames))),
    };
    let (l, line) = lines
        .next_nonempty()
        .ok_or(BvhError { line: lines.line, message: "the file ends after Frames: (expected Frame Time:)".into() })?;
    let ft = header_value(line, "frame time", l)?;
    let frame_time: f32 = match ft.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => v,
        _ => return err(l, format!("Frame Time: {:?} is not a positive number", truncate(ft))),
    };
    Ok((frames, frame_time))
}

/// The frame lines: `frames` rows of `stride` finite numbers, each handed to `builder` as it is
/// read (the numbers are never held whole). Lines after the last frame are ignored with a warning.
fn read_frames(
    lines: &mut Lines<'_>,
    frames: usize,
    stride: usize,
    builder: &mut ClipBuilder,
    warnings: &mut Vec<String>,
) -> Result<(), BvhError> {
    let mut row = vec![0.0; stride];
    let mut read_frames = 0usize;
    while let Some((l, line)) = lines.next_nonempty() {
        if read_frames == frames {
            warnings.push(format!("line {l}: data after the {frames} frames that Frames: declares is ignored"));
            break;
        }
        read_frame_line(line, l, read_frames + 1, &mut row)?;
        builder.push(&row);
        read_frames += 1;
    }
    if read_frames < frames {
        return err(
            lines.line,
            format!("the file ends after {read_frames} of the {frames} frames that Frames: declares (truncated?)"),
        );
    }
    Ok(())
}

/// Frame text worth a run of its own.
const BYTES_PER_RUN: usize = 256 << 10;

/// The frame lines (`text`, after `Frame Time:`) read in runs at once, each cut at a line start,
/// then joined: `None` where the text is too short to split, or where any run finds anything
/// but well-formed rows or the rows are not the `frames` declared, so that [`read_frames`]
/// reads it again and says what is wrong and where, with its warnings.
fn read_frames_in_runs(
    par: &dyn Parallel,
    text: &str,
    frames: usize,
    (skeleton, channels, stride): (&Skeleton, &[Vec<Channel>], usize),
) -> Option<ClipBuilder> {
    // A few runs per thread, so that threads that start late or run slowly share the work.
    let pieces = (4 * par.width()).min(text.len() / BYTES_PER_RUN);
    if par.width() < 2 || pieces < 2 || frames == 0 {
        return None;
    }
    let mut cuts = vec![0];
    for k in 1..pieces {
        let at = text.len() * k / pieces;
        let start = text.as_bytes().get(at..)?.iter().position(|&c| c == b'\n').map_or(text.len(), |i| at + i + 1);
        cuts.push(start.max(cuts[cuts.len() - 1]));
    }
    cuts.push(text.len());
    let run = |k: usize| -> Option<ClipBuilder> {
        let part = text.get(cuts[k]..cuts[k + 1])?;
        let cap = frames.min(part.len() / 2 / stride.max(1) + 1);
        let mut builder = ClipBuilder::new(skeleton, channels, cap);
        let mut lines = Lines { rest: part, line: 0 };
        let mut row = vec![0.0; stride];
        while let Some((_, line)) = lines.next_nonempty() {
            read_frame_line(line, 0, 0, &mut row).ok()?;
            builder.push(&row);
        }
        Some(builder)
    };
    let done: Vec<std::sync::Mutex<Option<ClipBuilder>>> = (0..pieces).map(|_| std::sync::Mutex::new(None)).collect();
    par.run(pieces, &|k| {
        if let (Some(b), Some(Ok(mut slot))) = (run(k), done.get(k).map(|m| m.lock())) {
            *slot = Some(b);
        }
    });
    // A run that is missing (malformed, or not run) sends the file to the serial reader.
    let mut runs = done.into_iter().map(|m| m.into_inner().ok().flatten());
    let mut builder = runs.next()??;
    for more in runs {
        builder.append(more?);
    }
    (builder.frames == frames).then_some(builder)
}

/// Reads one frame line (frame number `frame`, 1-based) of exactly `row.len()` finite numbers
/// into `row`.
fn read_frame_line(line: &str, l: usize, frame: usize, row: &mut [f32]) -> Result<(), BvhError> {
    let stride = row.len();
    let b = line.as_bytes();
    let mut got = 0usize;
    let mut i = 0;
    loop {
        while b.get(i).is_some_and(u8::is_ascii_whitespace) {
            i += 1;
        }
        let Some(rest) = b.get(i..).filter(|r| !r.is_empty()) else { break };
        let v = match scan_number(rest) {
            Some((v, n)) if rest.get(n).is_none_or(u8::is_ascii_whitespace) => {
                i += n;
                v
            }
            _ => {
                let end = rest.iter().position(u8::is_ascii_whitespace).map_or(b.len(), |n| i + n);
                let tok = line.get(i..end).unwrap_or("");
                i = end;
                match tok.parse::<f32>() {
                    Ok(v) if v.is_finite() => v,
                    Ok(_) => return err(l, format!("frame {frame}: value {tok} is not finite")),
                    Err(_) => return err(l, format!("frame {frame}: {:?} is not a number", truncate(tok))),
                }
            }
        };
        let Some(slot) = row.get_mut(got) else {
            return err(l, format!("frame {frame} has more than the {stride} numbers the channels need"));
        };
        *slot = v;
        got += 1;
    }
    if got != stride {
        return err(l, format!("frame {frame} has {got} numbers, expected {stride} (one per channel)"));
    }
    Ok(())
}

/// The clip being read, row by row: each row's positions and rotations appended frame by frame
/// to one buffer each, the layout the clip plays from (see `motion::track::shared_tracks`).
struct ClipBuilder {
    rest: Vec<Vec3>,
    joints: Vec<BuiltJoint>,
    frames: usize,
    /// Positions of the joints that have position channels, frame by frame.
    pos: Vec<Vec3>,
    /// Rotations of the joints that have rotation channels, frame by frame.
    rot: Vec<Quat>,
    pos_count: usize,
    rot_count: usize,
}

struct BuiltJoint {
    joint: usize,
    /// Slot in a frame's positions, if the joint has position channels.
    pos: Option<usize>,
    /// Slot in a frame's rotations, if the joint has rotation channels.
    rot: Option<usize>,
    /// Its position channels: axis and column in the row, in file order (`pos_count` of them).
    pos_channels: [(usize, usize); 3],
    pos_count: usize,
    /// Its rotation channels: axis and column in the row, in file order (`rot_count` of them;
    /// the rest repeat the first column, read and not used).
    rot_axes: [u8; 3],
    rot_cols: [usize; 3],
    rot_count: usize,
}

impl ClipBuilder {
    fn new(skeleton: &Skeleton, channels: &[Vec<Channel>], capacity: usize) -> Self {
        let mut joints = Vec::new();
        let mut col = 0;
        let (mut pos_count, mut rot_count) = (0, 0);
        for (j, ch) in channels.iter().enumerate() {
            if ch.is_empty() {
                continue;
            }
            let has_pos = ch.iter().any(|c| matches!(c, Channel::Position(_)));
            let has_rot = ch.iter().any(|c| matches!(c, Channel::Rotation(_)));
            let slot = |has: bool, count: &mut usize| {
                has.then(|| {
                    *count += 1;
                    *count - 1
                })
            };
            let pos = slot(has_pos, &mut pos_count);
            let rot = slot(has_rot, &mut rot_count);
            let mut built = BuiltJoint {
                joint: j,
                pos,
                rot,
                pos_channels: [(0, col); 3],
                pos_count: 0,
                rot_axes: [0; 3],
                rot_cols: [col; 3],
                rot_count: 0,
            };
            // A channel is never listed twice, so there are at most three of each kind.
            for (k, c) in ch.iter().enumerate() {
                match *c {
                    Channel::Position(a) if built.pos_count < 3 => {
                        built.pos_channels[built.pos_count] = (usize::from(a), col + k);
                        built.pos_count += 1;
                    }
                    Channel::Rotation(a) if built.rot_count < 3 => {
                        built.rot_axes[built.rot_count] = a;
                        built.rot_cols[built.rot_count] = col + k;
                        built.rot_count += 1;
                    }
                    _ => {}
                }
            }
            joints.push(built);
            col += ch.len();
        }
        let rest = skeleton.rest_local().iter().map(|t| t.translation).collect();
        Self {
            rest,
            joints,
            frames: 0,
            pos: Vec::with_capacity(capacity.saturating_mul(pos_count)),
            rot: Vec::with_capacity(capacity.saturating_mul(rot_count)),
            pos_count,
            rot_count,
        }
    }

    /// One frame's numbers, one per channel in file order.
    fn push(&mut self, row: &[f32]) {
        for b in &self.joints {
            if b.pos.is_some() {
                let mut p = self.rest[b.joint];
                for &(a, c) in &b.pos_channels[..b.pos_count] {
                    p[a] = row[c];
                }
                self.pos.push(p);
            }
            if let Some(r) = b.rot {
                let mut q = Quat::IDENTITY;
                for k in 0..b.rot_count {
                    let r = row[b.rot_cols[k]].to_radians();
                    q *= match b.rot_axes[k] {
                        0 => Quat::from_rotation_x(r),
                        1 => Quat::from_rotation_y(r),
                        _ => Quat::from_rotation_z(r),
                    };
                }
                // Unit up to rounding; the track normalises what it stores (`shared_tracks`).
                let q = match self.frames.checked_sub(1) {
                    Some(f) => crate::math::same_hemisphere(self.rot[f * self.rot_count + r], q),
                    None => q,
                };
                self.rot.push(q);
            }
        }
        self.frames += 1;
    }

    /// The rows of `more`, read on from where this one ends: each rotation turned, as a whole
    /// run, into the hemisphere of this one's last, as [`Self::push`] does frame to frame.
    fn append(&mut self, mut more: ClipBuilder) {
        let rc = self.rot_count;
        if let (Some(last), true) = (self.frames.checked_sub(1), more.frames > 0 && rc == more.rot_count) {
            for r in 0..rc {
                if self.rot[last * rc + r].dot(more.rot[r]) < 0.0 {
                    for q in more.rot.iter_mut().skip(r).step_by(rc) {
                        *q = -*q;
                    }
                }
            }
        }
        self.pos.append(&mut more.pos);
        self.rot.append(&mut more.rot);
        self.frames += more.frames;
    }

    fn finish(self, skeleton: &Skeleton, frame_time: f32, name: &str) -> Result<Clip, String> {
        let times: Vec<f32> = (0..self.frames).map(|f| f as f32 * frame_time).collect();
        self.finish_at(skeleton, times, frame_time, name)
    }

    /// The clip with the rows keyed at `times` (one per row pushed).
    fn finish_at(self, skeleton: &Skeleton, times: Vec<f32>, frame_time: f32, name: &str) -> Result<Clip, String> {
        let mut tracks = Vec::with_capacity(self.joints.len());
        let timeline = Timeline::new(times).map_err(|e| e.to_string())?;
        let mut pos = shared_tracks(&timeline, self.pos, self.pos_count).map_err(|e| e.to_string())?.into_iter();
        let mut rot = shared_tracks(&timeline, self.rot, self.rot_count).map_err(|e| e.to_string())?.into_iter();
        for b in self.joints {
            let translation = b.pos.and_then(|_| pos.next());
            let rotation = b.rot.and_then(|_| rot.next());
            tracks.push(JointTrack { joint: b.joint, translation, rotation, scale: None });
        }
        Clip::with_frame_period(name, frame_time, tracks, skeleton.len()).map_err(|e| e.to_string())
    }
}

fn parse_vec3<'a>(mut toks: impl Iterator<Item = &'a str>, line: usize, what: &str) -> Result<Vec3, BvhError> {
    let mut v = [0.0f32; 3];
    for (i, slot) in v.iter_mut().enumerate() {
        let Some(t) = toks.next() else {
            return err(line, format!("{what} has {i} numbers, expected 3"));
        };
        match t.parse::<f32>() {
            Ok(x) if x.is_finite() => *slot = x,
            Ok(_) => return err(line, format!("{what} value {t} is not finite")),
            Err(_) => return err(line, format!("{what} value {:?} is not a number", truncate(t))),
        }
    }
    if toks.next().is_some() {
        return err(line, format!("{what} has more than 3 numbers"));
    }
    Ok(Vec3::from_array(v))
}

/// Value after `key:` on a header line, case-insensitively (`Frames: 10`, `Frame Time: 0.01`).
fn header_value<'a>(line: &'a str, key: &str, l: usize) -> Result<&'a str, BvhError> {
    let t = line.trim();
    let Some(colon) = t.find(':') else {
        return err(l, format!("expected \"{key}:\", found {:?}", truncate(t)));
    };
    let (k, v) = t.split_at(colon);
    let k_norm: String = k.split_ascii_whitespace().collect::<Vec<_>>().join(" ").to_ascii_lowercase();
    if k_norm != key {
        return err(l, format!("expected \"{key}:\", found {:?}", truncate(t)));
    }
    Ok(v[1..].trim())
}

fn truncate(s: &str) -> String {
    s.chars().take(40).collect()
}
