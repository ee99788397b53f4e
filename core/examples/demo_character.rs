//! Writes the built-in demo character (`core::demo`) as a GLB.
//!
//! `cargo run -p retarget-core --example demo_character -- demo.glb`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).ok_or("usage: demo_character OUT.glb")?;
    std::fs::write(&out, retarget_core::behavior::demo::glb())?;
    println!("wrote {out}");
    Ok(())
}
