//! Signed-distance queries per second: the exact scene against its voxel grid.
//!
//! The scene is `assets/scenes/bench_obstacles.toml` (a floor, five boxes, a capsule and a
//! cylinder); 10,000 query points spread over the workspace.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use subdiff_sdf::{GridSpec, Scene, SignedDistance, VoxelGrid};

fn scene() -> Scene {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/scenes/bench_obstacles.toml"
    );
    Scene::from_toml_file(path).unwrap()
}

fn queries(c: &mut Criterion) {
    let scene = scene();
    let spec = GridSpec {
        min: [-0.2, -0.8, -0.1],
        max: [1.2, 0.8, 1.0],
        resolution: 0.01,
    };
    let grid = VoxelGrid::from_field(&scene, &spec).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let points: Vec<[f64; 3]> = (0..10_000)
        .map(|_| std::array::from_fn(|a| rng.random_range(spec.min[a]..spec.max[a])))
        .collect();
    let mut out = vec![0.0; points.len()];
    let mut group = c.benchmark_group("sdf_queries");
    group.throughput(Throughput::Elements(points.len() as u64));
    group.bench_function("exact_scene", |b| {
        b.iter(|| scene.distances(&points, &mut out))
    });
    group.bench_function("voxel_grid", |b| {
        b.iter(|| grid.distances(&points, &mut out))
    });
    group.bench_function("voxel_grid_with_gradient", |b| {
        b.iter(|| {
            points
                .iter()
                .map(|&p| grid.distance_and_gradient(p).1[2])
                .sum::<f64>()
        })
    });
    group.finish();
}

criterion_group!(benches, queries);
criterion_main!(benches);
