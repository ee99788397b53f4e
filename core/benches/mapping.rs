//! Mapping a 200-joint skeleton (issue 2: under 1 ms): the canonical humanoid plus hair chains
//! and face joints, with names removed so topology and geometry do all the work.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use retarget_core::{RawSkeleton, Skeleton, canonical, mapping, math::Transform, skeleton::RawJoint};

fn big_skeleton() -> Skeleton {
    let mut raw: RawSkeleton = canonical::raw();
    let head = raw.joints.iter().position(|j| j.name == "head").expect("head");
    // 12 hair chains of 9 joints falling behind the head, and 21 face joints.
    for chain in 0..12 {
        let a = chain as f32 / 12.0 * std::f32::consts::TAU;
        let mut parent = head;
        for k in 0..9 {
            let off =
                if k == 0 { Vec3::new(a.cos() * 0.08, 0.1, a.sin() * 0.08) } else { Vec3::new(0.0, -0.03, -0.01) };
            raw.joints.push(RawJoint::new(format!("hair{chain}_{k}"), Some(parent), Transform::from_translation(off)));
            parent = raw.joints.len() - 1;
        }
    }
    for f in 0..21 {
        let x = (f as f32 - 10.0) * 0.006;
        raw.joints.push(RawJoint::new(
            format!("face{f}"),
            Some(head),
            Transform::from_translation(Vec3::new(x, 0.03, 0.09)),
        ));
    }
    for (i, j) in raw.joints.iter_mut().enumerate() {
        j.name = format!("j{i}");
    }
    Skeleton::from_raw(&raw).expect("valid").0
}

fn bench(c: &mut Criterion) {
    let s = big_skeleton();
    assert!(s.len() >= 200, "{} joints", s.len());
    let r = mapping::auto_map(&s);
    assert!(r.humanoid, "{:?}", r.reason);
    c.bench_function(&format!("auto_map_{}_joints", s.len()), |b| b.iter(|| mapping::auto_map(&s)));
}

criterion_group!(benches, bench);
criterion_main!(benches);
