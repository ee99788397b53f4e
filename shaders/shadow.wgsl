// Soft contact shadows: a disc lying on the ground plane (world-space radius), darkest at the
// centre and fading to nothing at the rim. Same instance layout as the joint discs
// (`DiscGpu`: centre, radius, colour), the radius in world units here.

struct Globals {
    clip_from_world: mat4x4<f32>,
    viewport_px: vec2<f32>,
    _pad: vec2<f32>,
};

struct Shadow {
    @location(0) center: vec3<f32>,
    @location(1) radius: f32,
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, s: Shadow) -> VertexOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let corner = corners[vertex % 6u];
    let world = s.center + vec3<f32>(corner.x * s.radius, 0.0, corner.y * s.radius);
    var out: VertexOut;
    out.position = globals.clip_from_world * vec4<f32>(world, 1.0);
    out.uv = corner;
    out.color = s.color;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let d2 = dot(in.uv, in.uv);
    if (d2 > 1.0) {
        discard;
    }
    let falloff = 1.0 - smoothstep(0.0, 1.0, d2);
    return vec4<f32>(in.color.rgb, in.color.a * falloff);
}
