#![allow(clippy::unwrap_used, clippy::needless_range_loop)] // Example: a failure is reported by the panic.
//! Prints the 99th-percentile jerk (height-normalised to 1.75 m) of hips, head, hands and feet
//! of BVH files: the reference for the synthesiser's smoothness bound.
use glam::Mat4;
use retarget_core::{mapping, pose::local_to_model};
fn main() {
    for path in std::env::args().skip(1) {
        let bytes = std::fs::read(&path).unwrap();
        let im = retarget_core::import(&bytes, None, "c", &|_| None).unwrap();
        let s = &im.skeleton;
        let r = mapping::auto_map(s);
        let Some(clip) = im.clips.first() else { continue };
        let names = ["hips", "head", "leftHand", "rightHand", "leftFoot", "rightFoot"];
        let js: Vec<usize> = names.iter().filter_map(|n| mapping::bone(n).and_then(|b| r.joint(b))).collect();
        let p = s.rest_positions();
        let lo = p.iter().fold(glam::Vec3::MAX, |a, v| a.min(*v));
        let hi = p.iter().fold(glam::Vec3::MIN, |a, v| a.max(*v));
        let k = 1.75 / (hi - lo).max_element().max(1e-6);
        let mut local = s.rest_local().to_vec();
        let mut model = vec![Mat4::IDENTITY; s.len()];
        let mut pos = Vec::new();
        for f in 0..clip.frame_count() {
            clip.sample(s, clip.frame_time(f), &mut local);
            local_to_model(s, &local, &mut model);
            pos.push(js.iter().map(|&j| model[j].w_axis.truncate() * k).collect::<Vec<_>>());
        }
        let dt3 = clip.frame_period().powi(3);
        let mut all = Vec::new();
        for f in 3..pos.len() {
            for j in 0..js.len() {
                let d = pos[f][j] - 3.0 * pos[f - 1][j] + 3.0 * pos[f - 2][j] - pos[f - 3][j];
                all.push(d.length() / dt3);
            }
        }
        all.sort_by(f32::total_cmp);
        if all.is_empty() {
            continue;
        }
        println!(
            "{path}: {:.0} Hz p50 {:.0} p99 {:.0} m/s³",
            1.0 / clip.frame_period(),
            all[all.len() / 2],
            all[all.len() * 99 / 100]
        );
    }
}
