//! Parsing a ~50 MB BVH (issue 1: "well under a second"; issue 18: 300 MB/s) and writing it
//! back (issue 18: 200 MB/s).
//!
//! The file is generated here: a 55-joint Mixamo-like hierarchy (6 channels on the root, 3 on
//! every other joint) with smooth motion, repeated until it reaches 50 MB. With
//! `RETARGET_CORPUS` set, the corpus' three largest BVH files are parsed and written too.
//! Throughput is in decimal MB/s, the unit the issue states its bars in.

use std::fmt::Write as _;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn big_bvh(target_bytes: usize) -> String {
    let joints = 55;
    let mut s = String::from(
        "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 90 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
    );
    for j in 1..joints {
        let _ = write!(
            s,
            "{}JOINT J{j}\n{}{{\n{}OFFSET 0 5.5 1.25\n{}CHANNELS 3 Zrotation Xrotation Yrotation\n",
            "\t".repeat(j),
            "\t".repeat(j),
            "\t".repeat(j + 1),
            "\t".repeat(j + 1)
        );
    }
    let _ = write!(
        s,
        "{}End Site\n{}{{\n{}OFFSET 0 5 0\n{}}}\n",
        "\t".repeat(joints),
        "\t".repeat(joints),
        "\t".repeat(joints + 1),
        "\t".repeat(joints)
    );
    for j in (0..joints).rev() {
        let _ = writeln!(s, "{}}}", "\t".repeat(j));
    }
    let header_len = s.len();
    let mut body = String::with_capacity(target_bytes);
    let mut frames = 0usize;
    while header_len + body.len() < target_bytes {
        let t = frames as f32 / 120.0;
        let _ = write!(body, "{:.4} {:.4} {:.4}", t * 100.0, 90.0 + (t * 6.0).sin(), 0.5 * (t * 3.0).cos());
        for j in 0..joints {
            let a = (t * 2.0 + j as f32 * 0.1).sin() * 30.0;
            let _ = write!(body, " {:.4} {:.4} {:.4}", a, -a * 0.5, a * 0.25);
        }
        body.push('\n');
        frames += 1;
    }
    let _ = write!(s, "MOTION\nFrames: {frames}\nFrame Time: 0.0083333\n");
    s.push_str(&body);
    s
}

fn bench(c: &mut Criterion) {
    let text = big_bvh(50 * 1024 * 1024);
    let mut g = c.benchmark_group("bvh");
    g.sample_size(10);
    g.throughput(Throughput::BytesDecimal(text.len() as u64));
    g.bench_function("parse_50MB", |b| {
        b.iter(|| {
            let f = retarget_core::io::bvh::parse(text.as_bytes(), "big").expect("parses");
            assert!(f.clip.is_some());
            f
        });
    });
    // Writing the same motion back out: throughput in bytes written.
    let f = retarget_core::io::bvh::parse(text.as_bytes(), "big").expect("parses");
    let clip = f.clip.expect("clip");
    let written = retarget_core::io::bvh::write(&f.skeleton, Some(&clip), None).len();
    g.throughput(Throughput::BytesDecimal(written as u64));
    g.bench_function("write_50MB", |b| b.iter(|| retarget_core::io::bvh::write(&f.skeleton, Some(&clip), None).len()));
    g.finish();
    corpus(c);
}

/// The three largest BVH files under `RETARGET_CORPUS`, each parsed and written back.
fn corpus(c: &mut Criterion) {
    let Some(root) = std::env::var_os("RETARGET_CORPUS").map(std::path::PathBuf::from) else {
        eprintln!("RETARGET_CORPUS unset: the corpus BVH benches are skipped");
        return;
    };
    let mut files: Vec<(u64, std::path::PathBuf)> = ["bvh", "paired"]
        .iter()
        .filter_map(|d| std::fs::read_dir(root.join(d)).ok())
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")))
        .filter_map(|p| Some((std::fs::metadata(&p).ok()?.len(), p)))
        .collect();
    files.sort_by(|a, b| b.cmp(a));
    let mut g = c.benchmark_group("corpus_bvh");
    g.sample_size(20);
    for (_, path) in files.iter().take(3) {
        let Ok(bytes) = std::fs::read(path) else { continue };
        let name = path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        g.throughput(Throughput::BytesDecimal(bytes.len() as u64));
        g.bench_function(format!("parse {name}"), |b| b.iter(|| retarget_core::io::bvh::parse(&bytes, "clip")));
        let Ok(f) = retarget_core::io::bvh::parse(&bytes, "clip") else { continue };
        let Some(clip) = f.clip else { continue };
        let written = retarget_core::io::bvh::write(&f.skeleton, Some(&clip), None).len();
        g.throughput(Throughput::BytesDecimal(written as u64));
        g.bench_function(format!("write {name}"), |b| {
            b.iter(|| retarget_core::io::bvh::write(&f.skeleton, Some(&clip), None).len());
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
