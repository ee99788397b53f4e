//! The whole built-in behavior set onto the demo character (issue [6/6]): synthesising the set,
//! and moving every clip with foot-plant enforcement, in parallel over all cores as
//! `retarget behaviors` does. The bar is under one second for the set.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use retarget_app::behaviors::{Mapped, load_set, transfer_set};
use retarget_core::{
    behavior::demo,
    mapping::{JointMap, auto_map_imported},
    retarget::RetargetOptions,
};

fn bench(c: &mut Criterion) {
    #[allow(clippy::expect_used)]
    let set = load_set(None).expect("the default set loads");
    #[allow(clippy::expect_used)]
    let imported = demo::character().expect("the demo character imports");
    let map = JointMap::from_report(&auto_map_imported(&imported));
    let target = Mapped { imported: std::sync::Arc::new(imported), map };
    let which: Vec<usize> = (0..set.clips.len()).collect();
    let frames: usize = set.clips.iter().map(|c| c.clip().frame_count()).sum();
    let bone_frames = (frames * target.imported.skeleton.len()) as u64;
    println!(
        "default set: {} clips, {frames} frames, demo character {} joints, {} threads",
        set.clips.len(),
        target.imported.skeleton.len(),
        rayon::current_num_threads()
    );
    let mut g = c.benchmark_group("default_set");
    g.sample_size(10);
    g.bench_function("synthesise", |b| b.iter(|| load_set(None).map(|s| s.clips.len())));
    g.throughput(Throughput::Elements(bone_frames));
    g.bench_function("transfer_with_footplant_onto_demo", |b| {
        b.iter(|| transfer_set(&set, &which, &target, RetargetOptions::default()).len());
    });
    g.bench_function("synthesise_and_transfer", |b| {
        b.iter(|| load_set(None).map(|s| transfer_set(&s, &which, &target, RetargetOptions::default()).len()));
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
