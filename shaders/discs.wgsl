// Round markers (joints) with a radius in pixels: one instanced quad per disc, cut to a circle.
// Keep in sync with `DiscGpu` and `Globals` in renderer/src/scene.rs.

struct Globals {
    clip_from_world: mat4x4<f32>,
    // Viewport size in physical pixels.
    viewport_px: vec2<f32>,
    _pad: vec2<f32>,
};

struct Disc {
    @location(0) center: vec3<f32>,
    @location(1) radius_px: f32,
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, disc: Disc) -> VertexOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let corner = corners[vertex % 6u];
    let clip = globals.clip_from_world * vec4<f32>(disc.center, 1.0);
    // Two NDC units span the viewport, so a pixel is 2 / viewport_px.
    let offset_ndc = corner * disc.radius_px * 2.0 / globals.viewport_px;
    var out: VertexOut;
    out.position = vec4<f32>(clip.xy + offset_ndc * clip.w, clip.z, clip.w);
    out.uv = corner;
    out.color = disc.color;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    if (dot(in.uv, in.uv) > 1.0) {
        discard;
    }
    return in.color;
}
