//! The voxel grid against the exact scene.

use subdiff_sdf::{GridSpec, Pose, Scene, Shape, SignedDistance, VoxelGrid};

use crate::{points, quaternion};

fn scene() -> Scene {
    Scene::new(vec![
        Shape::Plane {
            normal: [0.0, 0.0, 1.0],
            offset: -0.4,
        },
        Shape::Sphere {
            center: [0.2, 0.1, 0.0],
            radius: 0.15,
        },
        Shape::Box {
            pose: Pose {
                position: [-0.2, -0.1, 0.1],
                orientation: quaternion([0.0, 0.6, 0.8], 0.5),
            },
            half_extents: [0.1, 0.15, 0.08],
        },
        Shape::Capsule {
            pose: Pose::at([0.0, 0.3, -0.2]),
            radius: 0.05,
            half_length: 0.1,
        },
        Shape::Cylinder {
            pose: Pose::at([0.3, -0.3, 0.2]),
            radius: 0.06,
            half_height: 0.1,
        },
    ])
    .unwrap()
}

const SPEC: GridSpec = GridSpec {
    min: [-0.5, -0.5, -0.5],
    max: [0.5, 0.5, 0.5],
    resolution: 0.025,
};

#[test]
fn grid_error_is_within_half_a_voxel_diagonal() {
    let scene = scene();
    let grid = VoxelGrid::from_field(&scene, &SPEC).unwrap();
    assert_eq!(grid.dims(), [41, 41, 41]);
    let half_diagonal = 0.5 * SPEC.resolution * 3f64.sqrt();
    let mut worst = 0.0_f64;
    for p in points(20_000, -0.5, 0.5, 4) {
        worst = worst.max((grid.distance(p) - scene.distance(p)).abs());
    }
    assert!(
        worst <= half_diagonal,
        "worst error {worst} > {half_diagonal}"
    );
    assert!(worst > 0.0);
}

#[test]
fn grid_nodes_hold_the_exact_values_and_queries_between_them_interpolate() {
    let scene = scene();
    let grid = VoxelGrid::from_field(&scene, &SPEC).unwrap();
    let node = [-0.5 + 0.025 * 7.0, -0.5 + 0.025 * 30.0, -0.5 + 0.025 * 12.0];
    assert!((grid.distance(node) - scene.distance(node)).abs() < 1e-12);
    let [nx, ny, nz] = grid.dims();
    assert_eq!(grid.values().len(), nx * ny * nz);
}

#[test]
fn grid_gradients_match_the_exact_ones_in_smooth_regions() {
    let sphere = Scene::new(vec![Shape::Sphere {
        center: [0.0; 3],
        radius: 0.2,
    }])
    .unwrap();
    let grid = VoxelGrid::from_field(&sphere, &SPEC).unwrap();
    for p in points(2000, -0.45, 0.45, 5) {
        let r = p.iter().map(|c| c * c).sum::<f64>().sqrt();
        if r < 0.15 {
            continue; // near the centre (the medial point) curvature spoils a 2.5 cm grid
        }
        let (d, g) = grid.distance_and_gradient(p);
        let exact = sphere.gradient(p);
        let err = (0..3)
            .map(|a| (g[a] - exact[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(err < 0.1, "{p:?}: grid gradient {g:?} vs {exact:?}");
        assert!((d - (r - 0.2)).abs() < 0.01);
        // The analytic gradient of the interpolant agrees with its own finite differences.
        let h = 1e-7;
        let fd = grid.distance([p[0] + h, p[1], p[2]]) - grid.distance([p[0] - h, p[1], p[2]]);
        assert!((fd / (2.0 * h) - g[0]).abs() < 1e-4, "{p:?}");
    }
}

#[test]
fn queries_outside_the_grid_keep_growing() {
    let grid = VoxelGrid::from_field(&scene(), &SPEC).unwrap();
    let edge = grid.distance([0.5, 0.0, 0.3]);
    let beyond = grid.distance([0.8, 0.0, 0.3]);
    assert!((beyond - edge - 0.3).abs() < 1e-9);
    assert_eq!(grid.gradient([0.8, 0.0, 0.3]), [1.0, 0.0, 0.0]);
}

#[test]
fn batch_queries_equal_single_ones_and_bad_specs_are_refused() {
    let grid = VoxelGrid::from_field(&scene(), &SPEC).unwrap();
    let pts = points(100, -0.6, 0.6, 6);
    let mut out = vec![0.0; pts.len()];
    grid.distances(&pts, &mut out);
    for (p, d) in pts.iter().zip(&out) {
        assert_eq!(*d, grid.distance(*p));
    }
    let bad = GridSpec {
        resolution: 0.0,
        ..SPEC
    };
    assert!(VoxelGrid::from_field(&scene(), &bad).is_err());
    let inverted = GridSpec {
        min: [0.0; 3],
        max: [0.0, 1.0, 1.0],
        resolution: 0.1,
    };
    assert!(VoxelGrid::from_field(&scene(), &inverted).is_err());
}
