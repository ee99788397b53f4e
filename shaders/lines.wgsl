// Thick lines in world space with a screen-space width: one instanced quad per segment.
// Keep in sync with `LineSegmentGpu` and `Globals` in renderer/src/lines.rs.

struct Globals {
    clip_from_world: mat4x4<f32>,
    // Viewport size in physical pixels.
    viewport_px: vec2<f32>,
    _pad: vec2<f32>,
};

struct Segment {
    @location(0) a: vec3<f32>,
    @location(1) width_px: f32,
    @location(2) b: vec3<f32>,
    @location(3) _pad: f32,
    @location(4) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, seg: Segment) -> VertexOut {
    // Two triangles: corners (end, side) = (0,-1) (1,-1) (1,1) (0,-1) (1,1) (0,1).
    var ends = array<f32, 6>(0.0, 1.0, 1.0, 0.0, 1.0, 0.0);
    var sides = array<f32, 6>(-1.0, -1.0, 1.0, -1.0, 1.0, 1.0);
    let end = ends[vertex % 6u];
    let side = sides[vertex % 6u];
    let ca = globals.clip_from_world * vec4<f32>(seg.a, 1.0);
    let cb = globals.clip_from_world * vec4<f32>(seg.b, 1.0);
    // Pixel-space direction between the projected ends (guarding w near zero).
    let na = ca.xy / max(abs(ca.w), 1e-6);
    let nb = cb.xy / max(abs(cb.w), 1e-6);
    var dir = (nb - na) * globals.viewport_px;
    if (length(dir) < 1e-6) {
        dir = vec2<f32>(1.0, 0.0);
    }
    let normal_px = normalize(vec2<f32>(-dir.y, dir.x));
    let offset_ndc = normal_px * seg.width_px / globals.viewport_px;
    let c = mix(ca, cb, end);
    var out: VertexOut;
    out.position = vec4<f32>(c.xy + offset_ndc * side * c.w, c.z, c.w);
    out.color = seg.color;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return in.color;
}
