//! Writes every clip of a behavior-set manifest, synthesised on the canonical skeleton, as BVH.
//!
//! `cargo run -p retarget-core --example synth_dump -- assets/behaviors/default/manifest.json OUT_DIR`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (manifest, out) = match args.as_slice() {
        [_, m, o] => (m, o),
        _ => return Err("usage: synth_dump MANIFEST OUT_DIR".into()),
    };
    let m = retarget_core::behavior::set::parse(&std::fs::read(manifest)?)?;
    std::fs::create_dir_all(out)?;
    let skeleton = retarget_core::canonical::skeleton();
    for e in &m.clips {
        let retarget_core::behavior::set::Source::Synth(spec) = e.source() else { continue };
        let s = retarget_core::behavior::synth::synthesize(spec, m.frame_rate)?;
        let clip = s.to_clip(&e.name)?;
        let bvh = retarget_core::io::bvh::write(&skeleton, Some(&clip), None);
        std::fs::write(format!("{out}/{}.bvh", e.name), bvh)?;
        println!("{}: {} frames, unreachable {}", e.name, s.poses.len(), s.unreachable);
    }
    Ok(())
}
