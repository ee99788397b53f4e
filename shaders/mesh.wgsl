// Linear-blend skinned triangle meshes: up to four joints per vertex, the skinning matrices
// (world from bind pose, per joint) in a storage buffer, morph targets added to the bind-pose
// position before skinning (each active target's offsets, weighted), a base colour and simple
// lighting (a light from above the camera plus ambient, both sides lit), times the base-colour
// texture. Keep in sync with `MeshVertexGpu`, `MeshUniformGpu` and `MorphGpu` in
// renderer/src/mesh.rs.

struct Globals {
    clip_from_world: mat4x4<f32>,
    viewport_px: vec2<f32>,
    _pad: vec2<f32>,
};

struct MeshUniform {
    color: vec4<f32>,
    // Direction toward the light, world space.
    light_dir: vec4<f32>,
    // Skinning matrices and active morph targets of this draw (the buffers may hold more).
    counts: vec4<u32>,
};

struct Vertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) joints: vec4<u32>,
    @location(3) weights: vec4<f32>,
    @location(4) uv: vec2<f32>,
};

struct Morph {
    // Offset of the target's first vertex in `morphs`.
    base: u32,
    weight: f32,
};

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) uv: vec2<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(1) @binding(0) var<storage, read> skin: array<mat4x4<f32>>;
@group(1) @binding(1) var<uniform> mesh: MeshUniform;
// Base-colour texture (display values; a 1x1 white texture when the material has none).
@group(1) @binding(2) var base_color: texture_2d<f32>;
@group(1) @binding(3) var base_sampler: sampler;
// Every morph target's position offsets, target-major, and the draw's active targets.
@group(1) @binding(4) var<storage, read> morphs: array<vec4<f32>>;
@group(1) @binding(5) var<storage, read> active_morphs: array<Morph>;

@vertex
fn vs_main(v: Vertex, @builtin(vertex_index) vid: u32) -> VertexOut {
    let n = min(arrayLength(&skin), mesh.counts.x);
    var position = v.position;
    let offsets = arrayLength(&morphs);
    let active_count = min(arrayLength(&active_morphs), mesh.counts.y);
    for (var k = 0u; k < active_count; k = k + 1u) {
        let a = active_morphs[k];
        let i = a.base + vid;
        if (a.weight != 0.0 && i < offsets) {
            position = position + morphs[i].xyz * a.weight;
        }
    }
    var m = mat4x4<f32>(vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0));
    var total = 0.0;
    for (var i = 0u; i < 4u; i = i + 1u) {
        let w = v.weights[i];
        let j = v.joints[i];
        if (w > 0.0 && j < n) {
            m = m + skin[j] * w;
            total = total + w;
        }
    }
    if (total <= 0.0) {
        // Unweighted vertices follow the first joint.
        m = skin[0];
    } else {
        m = m * (1.0 / total);
    }
    let world = m * vec4<f32>(position, 1.0);
    var out: VertexOut;
    out.position = globals.clip_from_world * world;
    out.normal = (m * vec4<f32>(v.normal, 0.0)).xyz;
    out.uv = v.uv;
    return out;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    if (!front) {
        n = -n;
    }
    let l = normalize(mesh.light_dir.xyz);
    let diffuse = abs(dot(n, l));
    let shade = 0.38 + 0.62 * diffuse;
    let tex = textureSample(base_color, base_sampler, in.uv);
    return vec4<f32>(mesh.color.rgb * tex.rgb * shade, mesh.color.a);
}
