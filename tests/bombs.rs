//! Acceptance (issue [20], point 2): decompression bombs. A small GLB whose accessor, morph
//! targets, Draco primitive or meshopt buffer claims more than the memory limit (48 bytes per
//! byte of input, at least 256 MB: `io::memory_limit`) is refused through the CLI with exit 2
//! and an error naming the place, before anything is decoded: each import allocates under
//! 100 MB (counted by this binary's allocator) and returns at once.

use std::{
    alloc::{GlobalAlloc, Layout, System},
    sync::{
        Mutex,
        atomic::{AtomicUsize, Ordering},
    },
};

use retarget_tests::{rejects, write_file as write};
use serde_json::{Value, json};

/// The system allocator, counting the bytes live and the most live since [`reset_peak`].
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// Unsafe code in a test (the project's only other is app/src/espeak.rs, the espeak-ng calls): a
// global allocator is an unsafe trait. SAFETY: every call is passed on to the system allocator
// unchanged; only counters are kept.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is the system allocator's.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// One measurement at a time (the counters are the process's).
static SERIAL: Mutex<()> = Mutex::new(());

/// `f`'s peak allocation above what was live when it started, in bytes, and its time.
fn measured(f: impl FnOnce()) -> (usize, std::time::Duration) {
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let t = std::time::Instant::now();
    f();
    (PEAK.load(Ordering::Relaxed).saturating_sub(base), t.elapsed())
}

/// A GLB of `json` and `bin`.
fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
    retarget_core::io::gltf::glb(serde_json::to_vec(json).expect("json"), bin.to_vec()).expect("glb")
}

/// A triangle under a joint: positions in the binary chunk (accessor 0), the mesh's primitive
/// given by the caller, with `accessors` after the first.
fn document(primitive: Value, accessors: &[Value], extra: &[(&str, Value)]) -> Value {
    let mut all = vec![json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
        "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]})];
    all.extend_from_slice(accessors);
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "root", "children": [1]}, {"name": "tri", "mesh": 0}],
        "meshes": [{"primitives": [primitive]}],
        "accessors": all,
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "buffers": [{"byteLength": 36}],
    });
    for (k, v) in extra {
        doc[*k] = v.clone();
    }
    doc
}

const TRIANGLE: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];

fn triangle_bytes() -> Vec<u8> {
    TRIANGLE.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Each bomb: exit 2 through the CLI naming the file and the place, under 100 MB and 1 s
/// (a guard against decoding what is claimed, not a timing: a refusal takes milliseconds).
fn refused(name: &str, bytes: &[u8], needles: &[&str]) {
    let _one = SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let d = tempfile::tempdir().expect("tempdir");
    let path = write(d.path(), name, bytes);
    let (peak, took) = measured(|| rejects(&path, needles));
    println!("{name} ({} bytes): refused, peak {:.1} MB, {took:?}", bytes.len(), peak as f64 / 1e6);
    assert!(peak < 100_000_000, "{name}: {peak} bytes allocated");
    assert!(took < std::time::Duration::from_secs(1), "{name}: {took:?}");
}

#[test]
fn a_zero_filled_accessor_claiming_gigabytes_is_refused() {
    // POSITION without a buffer view: 3 billion zero vectors, 36 GB.
    let prim = json!({"attributes": {"POSITION": 1}});
    let doc = document(
        prim,
        &[
            json!({"componentType": 5126, "count": 3_000_000_000u64, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]}),
        ],
        &[],
    );
    refused(
        "zeros.glb",
        &glb(&doc, &triangle_bytes()),
        &["accessors[1]", "claims 3000000000 elements", "corrupt or hostile"],
    );
}

#[test]
fn morph_targets_reusing_one_accessor_past_the_limit_are_refused() {
    // 50 000 morph targets that each name one zero-filled 100 000-vertex accessor: 750 kB
    // of JSON asking for 60 GB.
    let targets: Vec<Value> = (0..50_000).map(|_| json!({"POSITION": 1})).collect();
    let prim = json!({"attributes": {"POSITION": 0}, "targets": targets});
    let doc = document(prim, &[json!({"componentType": 5126, "count": 100_000, "type": "VEC3"})], &[]);
    refused(
        "morphs.glb",
        &glb(&doc, &triangle_bytes()),
        &["meshes[0].primitives[0]", "50000 morph targets", "more than this file may decode to"],
    );
}

#[test]
fn a_draco_primitive_claiming_billions_of_points_is_refused() {
    // The Draco stream is never reached: its accessors claim two billion points.
    let ext = "KHR_draco_mesh_compression";
    let prim = json!({"attributes": {"POSITION": 1}, "indices": 2,
        "extensions": {ext: {"bufferView": 1, "attributes": {"POSITION": 0}}}});
    let accessors = [
        json!({"componentType": 5126, "count": 2_000_000_000u64, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]}),
        json!({"componentType": 5125, "count": 6_000_000_000u64, "type": "SCALAR"}),
    ];
    let mut bin = triangle_bytes();
    bin.extend_from_slice(b"DRACO\x02\x02\x01\x01\x00\x00\x00");
    let views = json!([{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 12}]);
    let doc = document(
        prim,
        &accessors,
        &[
            ("bufferViews", views),
            ("buffers", json!([{"byteLength": 48}])),
            ("extensionsUsed", json!([ext])),
            ("extensionsRequired", json!([ext])),
        ],
    );
    refused("draco.glb", &glb(&doc, &bin), &["accessors[1]", "claims 2000000000 elements", "corrupt or hostile"]);
}

#[test]
fn a_meshopt_fallback_buffer_claiming_gigabytes_is_refused() {
    // The fallback buffer the decoded views fill claims 4 GB from 12 compressed bytes.
    let ext = "EXT_meshopt_compression";
    let prim = json!({"attributes": {"POSITION": 1}});
    let accessors = [
        json!({"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}),
    ];
    let mut bin = triangle_bytes();
    bin.extend_from_slice(&[0xA0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
    let views = json!([
        {"buffer": 0, "byteLength": 36},
        {"buffer": 0, "byteOffset": 36, "byteLength": 12},
        {"buffer": 1, "byteLength": 36, "byteStride": 12, "extensions": {ext: {
            "buffer": 0, "byteOffset": 36, "byteLength": 12, "byteStride": 12, "count": 3, "mode": "ATTRIBUTES"}}}
    ]);
    let buffers =
        json!([{"byteLength": 48}, {"byteLength": 4_000_000_000u64, "extensions": {ext: {"fallback": true}}}]);
    let doc = document(
        prim,
        &accessors,
        &[
            ("bufferViews", views),
            ("buffers", buffers),
            ("extensionsUsed", json!([ext])),
            ("extensionsRequired", json!([ext])),
        ],
    );
    refused("meshopt.glb", &glb(&doc, &bin), &["buffers[1]", "fallback buffer"]);
}

/// The limit scales with the file, so a real large file is not refused: the same morph-target
/// reuse at a size a character has (52 ARKit targets of 20 000 vertices, 12 MB) opens.
#[test]
fn a_real_sized_morph_set_opens() {
    let _one = SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let targets: Vec<Value> = (0..52).map(|_| json!({"POSITION": 1})).collect();
    let prim = json!({"attributes": {"POSITION": 0}, "targets": targets});
    let doc = document(prim, &[json!({"componentType": 5126, "count": 20_000, "type": "VEC3"})], &[]);
    let d = tempfile::tempdir().expect("tempdir");
    let path = write(d.path(), "arkit.glb", &glb(&doc, &triangle_bytes()));
    let (code, out, err) = retarget_tests::run_cli(&["inspect".as_ref(), path.as_os_str()]);
    assert_eq!(code, 0, "{out}{err}");
}
