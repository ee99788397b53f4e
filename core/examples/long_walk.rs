//! Writes a long steady walk as BVH (120 Hz), for trying hour-long takes in the studio and CLI:
//! `cargo run --release -p retarget-core --example long_walk -- OUT.bvh [SECONDS]` (default 3600).

use std::io::Write as _;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args.next().ok_or("usage: long_walk OUT.bvh [SECONDS]")?;
    let seconds: f32 = args.next().map_or(Ok(3600.0), |s| s.parse())?;
    let mut f = std::io::BufWriter::new(std::fs::File::create(&out)?);
    let frames = retarget_core::behavior::synth::long::write_walk_bvh(seconds, 120.0, &mut f)?;
    f.flush()?;
    println!("wrote {out}: {frames} frames at 120 Hz");
    Ok(())
}
