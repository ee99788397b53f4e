//! Every WGSL file in `shaders/` parses and validates with naga (no GPU needed), and every file
//! there is embedded by the renderer.

use std::path::Path;

/// Parses and validates WGSL as wgpu would; the error text names the line.
fn check(source: &str) -> Result<(), String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    let mut v = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all());
    v.validate(&module).map(|_| ()).map_err(|e| e.emit_to_string(source))
}

fn validate(name: &str, source: &str) {
    if let Err(e) = check(source) {
        panic!("{name}: {e}");
    }
}

#[test]
fn every_shader_validates() {
    for (name, source) in retarget_renderer::shaders::ALL {
        validate(name, source);
    }
}

#[test]
fn every_shader_file_is_embedded() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .expect("shaders folder")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    on_disk.sort();
    let mut embedded: Vec<String> = retarget_renderer::shaders::ALL.iter().map(|(n, _)| (*n).to_string()).collect();
    embedded.sort();
    assert_eq!(on_disk, embedded);
}

#[test]
fn a_broken_shader_is_rejected() {
    let wrong_type = "@vertex fn vs_main() -> @builtin(position) vec4<f32> { return 1.0; }";
    assert!(check(wrong_type).is_err(), "returning a scalar for a vec4 must fail");
    assert!(check("fn main( {").is_err(), "syntax error");
}
