//! BVH reader: any channel count and order per joint, position channels on any joint, End Site,
//! CRLF/tabs, names with spaces or colons, a root with no channels.

use glam::{EulerRot, Quat, Vec3};

use crate::{
    math::Transform,
    motion::{Clip, Interpolation, JointTrack, Track},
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
    let text = String::from_utf8_lossy(bytes);
    let mut lines = Lines { rest: &text, line: 0 };
    let mut warnings = Vec::new();
    expect_hierarchy(&mut lines)?;
    let hierarchy = read_hierarchy(&mut lines, &mut warnings)?;
    let (skeleton, channels) = order_skeleton(hierarchy)?;
    let (frames, frame_time) = read_motion_header(&mut lines)?;
    let stride: usize = channels.iter().map(Vec::len).sum();
    let data = read_frames(&mut lines, frames, stride, bytes.len(), &mut warnings)?;
    let clip = if frames == 0 {
        None
    } else {
        Some(
            build_clip(&skeleton, &channels, &data, frames, frame_time, clip_name)
                .map_err(|m| BvhError { line: 0, message: m })?,
        )
    };
    Ok(BvhFile { skeleton, channels, frame_time, clip, warnings })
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

/// The frame lines: `frames` rows of `stride` finite numbers. Memory is reserved for no more rows
/// than `byte_len` (the file size) could hold. Lines after the last frame are ignored with a warning.
fn read_frames(
    lines: &mut Lines<'_>,
    frames: usize,
    stride: usize,
    byte_len: usize,
    warnings: &mut Vec<String>,
) -> Result<Vec<f32>, BvhError> {
    let cap = frames.min(byte_len / 2 / stride.max(1) + 1);
    let mut data: Vec<f32> = Vec::with_capacity(cap * stride);
    let mut read_frames = 0usize;
    while let Some((l, line)) = lines.next_nonempty() {
        if read_frames == frames {
            warnings.push(format!("line {l}: data after the {frames} frames that Frames: declares is ignored"));
            break;
        }
        read_frame_line(line, l, read_frames + 1, stride, &mut data)?;
        read_frames += 1;
    }
    if read_frames < frames {
        return err(
            lines.line,
            format!("the file ends after {read_frames} of the {frames} frames that Frames: declares (truncated?)"),
        );
    }
    Ok(data)
}

/// Appends one frame line (frame number `frame`, 1-based) of exactly `stride` finite numbers to `data`.
fn read_frame_line(line: &str, l: usize, frame: usize, stride: usize, data: &mut Vec<f32>) -> Result<(), BvhError> {
    let before = data.len();
    for tok in line.split_ascii_whitespace() {
        let Ok(v) = tok.parse::<f32>() else {
            return err(l, format!("frame {frame}: {:?} is not a number", truncate(tok)));
        };
        if !v.is_finite() {
            return err(l, format!("frame {frame}: value {tok} is not finite"));
        }
        if data.len() - before == stride {
            return err(l, format!("frame {frame} has more than the {stride} numbers the channels need"));
        }
        data.push(v);
    }
    let got = data.len() - before;
    if got != stride {
        return err(l, format!("frame {frame} has {got} numbers, expected {stride} (one per channel)"));
    }
    Ok(())
}

fn build_clip(
    skeleton: &Skeleton,
    channels: &[Vec<Channel>],
    data: &[f32],
    frames: usize,
    frame_time: f32,
    name: &str,
) -> Result<Clip, String> {
    let stride: usize = channels.iter().map(Vec::len).sum();
    let times: Vec<f32> = (0..frames).map(|f| f as f32 * frame_time).collect();
    let mut tracks = Vec::new();
    let mut col = 0;
    for (j, ch) in channels.iter().enumerate() {
        if ch.is_empty() {
            continue;
        }
        let has_pos = ch.iter().any(|c| matches!(c, Channel::Position(_)));
        let has_rot = ch.iter().any(|c| matches!(c, Channel::Rotation(_)));
        let offset = skeleton.rest_local()[j].translation;
        let mut pos = Vec::with_capacity(if has_pos { frames } else { 0 });
        let mut rot = Vec::with_capacity(if has_rot { frames } else { 0 });
        for f in 0..frames {
            let row = &data[f * stride + col..f * stride + col + ch.len()];
            let mut p = offset;
            let mut q = Quat::IDENTITY;
            for (c, &v) in ch.iter().zip(row) {
                match *c {
                    Channel::Position(a) => p[a as usize] = v,
                    Channel::Rotation(a) => {
                        let r = v.to_radians();
                        q *= match a {
                            0 => Quat::from_rotation_x(r),
                            1 => Quat::from_rotation_y(r),
                            _ => Quat::from_rotation_z(r),
                        };
                    }
                }
            }
            if has_pos {
                pos.push(p);
            }
            if has_rot {
                let q = q.normalize();
                let q = match rot.last() {
                    Some(prev) => crate::math::same_hemisphere(*prev, q),
                    None => q,
                };
                rot.push(q);
            }
        }
        col += ch.len();
        let translation = if has_pos {
            Some(Track::new(times.clone(), pos, Interpolation::Linear).map_err(|e| e.to_string())?)
        } else {
            None
        };
        let rotation = if has_rot {
            Some(Track::new(times.clone(), rot, Interpolation::Linear).map_err(|e| e.to_string())?)
        } else {
            None
        };
        tracks.push(JointTrack { joint: j, translation, rotation, scale: None });
    }
    Clip::with_frame_period(name, frame_time, tracks, skeleton.len()).map_err(|e| e.to_string())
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

/// Euler angles (degrees) for a rotation in the given channel order, such that applying the
/// channel rotations left to right reproduces `q`. Orders are the 6 Tait–Bryan permutations.
#[must_use]
pub fn euler_degrees(q: Quat, order: [u8; 3]) -> [f32; 3] {
    let rot = match order {
        [0, 1, 2] => EulerRot::XYZ,
        [0, 2, 1] => EulerRot::XZY,
        [1, 0, 2] => EulerRot::YXZ,
        [1, 2, 0] => EulerRot::YZX,
        [2, 0, 1] => EulerRot::ZXY,
        _ => EulerRot::ZYX,
    };
    let (a, b, c) = q.to_euler(rot);
    [a.to_degrees(), b.to_degrees(), c.to_degrees()]
}
