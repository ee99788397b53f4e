//! Structure-aware BVH: a joint tree, channel lists and frame values generated from the fuzzed
//! bytes (`arbitrary`) and written as BVH text, so every input is past the tokenizer and the
//! fuzzer spends its time in the hierarchy, channel and motion logic and the mapping after it.
#![no_main]

use std::fmt::Write as _;

use libfuzzer_sys::{
    arbitrary::{self, Arbitrary, Unstructured},
    fuzz_target,
};
use retarget_core::io::{self, Format};

#[derive(Arbitrary, Debug)]
struct Joint {
    /// Index into a list of common joint names (or a generated one).
    name: u8,
    offset: [i8; 3],
    /// Channel layout: none, three rotations in one of six orders, or six.
    channels: u8,
    end_site: Option<[i8; 3]>,
    /// How many of the following joints are this joint's children (the tree is built from a
    /// flat list, so its depth is bounded by its length).
    children: u8,
}

#[derive(Arbitrary, Debug)]
struct Bvh {
    joints: Vec<Joint>,
    frames: u8,
    /// Declared frames differ from the rows present.
    declared: Option<u8>,
    frame_time: u8,
    values: Vec<i16>,
    crlf: bool,
}

const NAMES: [&str; 16] = [
    "Hips", "Spine", "Chest", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "RightArm",
    "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "mixamorig:Hips", "Left Toe Base",
];
const ORDERS: [&str; 6] = ["X Y Z", "X Z Y", "Y X Z", "Y Z X", "Z X Y", "Z Y X"];

fn write_joint(b: &Bvh, at: &mut usize, depth: usize, out: &mut String, stride: &mut usize) {
    let Some(j) = b.joints.get(*at) else { return };
    *at += 1;
    let ind = "\t".repeat(depth.min(12));
    let kw = if depth == 0 { "ROOT" } else { "JOINT" };
    let name = NAMES.get(usize::from(j.name)).map_or_else(|| format!("j{}", j.name), |n| (*n).to_string());
    let [x, y, z] = j.offset;
    let _ = write!(out, "{ind}{kw} {name}\n{ind}{{\n{ind}\tOFFSET {x} {y}.5 {z}\n");
    let order = ORDERS[usize::from(j.channels) % 6].replace(' ', "rotation ") + "rotation";
    match j.channels / 6 % 3 {
        0 => {
            let _ = writeln!(out, "{ind}\tCHANNELS 3 {order}");
            *stride += 3;
        }
        1 => {
            let _ = writeln!(out, "{ind}\tCHANNELS 6 Xposition Yposition Zposition {order}");
            *stride += 6;
        }
        _ => {}
    }
    for _ in 0..j.children.min(4) {
        if *at < b.joints.len().min(96) {
            write_joint(b, at, depth + 1, out, stride);
        }
    }
    if let Some([x, y, z]) = j.end_site {
        let _ = write!(out, "{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET {x} {y} {z}\n{ind}\t}}\n");
    }
    let _ = writeln!(out, "{ind}}}");
}

fuzz_target!(|data: &[u8]| {
    let Ok(b) = Bvh::arbitrary(&mut Unstructured::new(data)) else { return };
    if b.joints.is_empty() {
        return;
    }
    let mut text = String::from("HIERARCHY\n");
    let (mut at, mut stride) = (0, 0);
    write_joint(&b, &mut at, 0, &mut text, &mut stride);
    let frames = usize::from(b.frames);
    let declared = b.declared.map_or(frames, usize::from);
    let _ = write!(text, "MOTION\nFrames: {declared}\nFrame Time: 0.0{}\n", u16::from(b.frame_time) + 1);
    let mut k = 0;
    for _ in 0..frames {
        for c in 0..stride {
            let v = b.values.get(k % b.values.len().max(1)).copied().unwrap_or(0);
            k += 1;
            let _ = write!(text, "{}{}.{}", if c == 0 { "" } else { " " }, v / 100, (v % 100).unsigned_abs());
        }
        text.push('\n');
    }
    let text = if b.crlf { text.replace('\n', "\r\n") } else { text };
    if let Ok(im) = io::import(text.as_bytes(), Some(Format::Bvh), "fuzz", &|_| None) {
        let _ = retarget_core::mapping::auto_map(&im.skeleton);
    }
});
