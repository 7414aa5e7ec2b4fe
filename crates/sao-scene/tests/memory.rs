//! Peak memory of a load: a 4 MB GLB whose 300
//! buffers have no `uri` must not get a copy of the BIN chunk each (300 x 4 MB).
//! Measured with a counting global allocator (its own test binary).

#[path = "loader/support.rs"]
mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static NOW: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = NOW.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        NOW.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn three_hundred_uri_less_buffers_allocate_no_copies() {
    let model = support::Model::triangle(0.0);
    let (mut json, mut bin, _) = model.build();
    bin.resize(4 << 20, 0);
    json["buffers"][0]["byteLength"] = serde_json::json!(bin.len());
    let extra: Vec<_> = (1..300)
        .map(|_| serde_json::json!({"byteLength": 0}))
        .collect();
    json["buffers"].as_array_mut().unwrap().extend(extra);
    let bytes = support::glb(&json, &bin);
    let dir = std::env::temp_dir().join(format!("sao-scene-memory-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("amplified.glb");
    std::fs::write(&path, &bytes).unwrap();
    let file = bytes.len();
    drop((bytes, bin, json));

    let before = NOW.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let scene = sao_scene::load_gltf(&path).expect("buffer 0 is the BIN chunk; it loads");
    let peak = PEAK.load(Ordering::Relaxed) - before;
    support::matches(&scene, &model).unwrap();
    let geometry: usize = scene
        .objects
        .iter()
        .map(|o| o.positions.len() * 24 + o.indices.len() * 4)
        .sum();
    println!(
        "file {file} bytes, peak allocated during the load {peak} bytes ({:.2}x the file)",
        peak as f64 / file as f64
    );
    assert!(
        peak < 2 * file + geometry + (1 << 20),
        "peak {peak} bytes for a {file}-byte file"
    );
    std::fs::remove_dir_all(&dir).ok();
}
