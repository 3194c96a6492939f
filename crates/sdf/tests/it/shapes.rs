//! Exact distances: analytic values, signs, gradients, unions.

use subdiff_sdf::{Pose, Scene, Shape, SignedDistance};

use crate::{points, quaternion};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

#[test]
fn each_primitive_matches_its_analytic_distance() {
    let plane = Shape::Plane {
        normal: [0.0, 0.0, 2.0],
        offset: 0.0,
    };
    let sphere = Shape::Sphere {
        center: [1.0, 0.0, 0.0],
        radius: 0.5,
    };
    let cube = Shape::Box {
        pose: Pose::at([0.0, 0.0, 1.0]),
        half_extents: [0.1, 0.2, 0.3],
    };
    let capsule = Shape::Capsule {
        pose: Pose::default(),
        radius: 0.1,
        half_length: 0.5,
    };
    let cylinder = Shape::Cylinder {
        pose: Pose::default(),
        radius: 0.2,
        half_height: 0.4,
    };
    let scene = Scene::new(vec![plane, sphere, cube, capsule, cylinder]).unwrap();
    let [plane, sphere, cube, capsule, cylinder] = scene.shapes() else {
        unreachable!()
    };

    assert!(close(plane.distance([3.0, -2.0, 0.25]), 0.25)); // normal normalised
    assert!(close(plane.distance([0.0, 0.0, -0.5]), -0.5));
    assert!(close(sphere.distance([1.0, 2.0, 0.0]), 1.5));
    assert!(close(sphere.distance([1.0, 0.0, 0.0]), -0.5));
    // Box: a face, an edge, a corner, and inside (nearest face).
    assert!(close(cube.distance([0.5, 0.0, 1.0]), 0.4));
    assert!(close(
        cube.distance([0.4, 0.6, 1.0]),
        (0.3f64 * 0.3 + 0.4 * 0.4).sqrt()
    ));
    assert!(close(
        cube.distance([0.2, 0.4, 1.5]),
        (0.01f64 + 0.04 + 0.04).sqrt()
    ));
    assert!(close(cube.distance([0.05, 0.0, 1.0]), -0.05));
    // Capsule: beside the segment, beyond a cap, on the axis.
    assert!(close(capsule.distance([0.3, 0.0, 0.2]), 0.2));
    assert!(close(capsule.distance([0.0, 0.0, 0.9]), 0.3));
    assert!(close(capsule.distance([0.0, 0.0, 0.0]), -0.1));
    // Cylinder: side, cap, rim, inside.
    assert!(close(cylinder.distance([0.5, 0.0, 0.0]), 0.3));
    assert!(close(cylinder.distance([0.0, 0.1, 0.6]), 0.2));
    assert!(close(cylinder.distance([0.5, 0.0, 0.8]), 0.5));
    assert!(close(cylinder.distance([0.0, 0.0, 0.3]), -0.1));
}

#[test]
fn poses_rotate_and_translate_the_shape() {
    // A box long along local x, turned 90 degrees about z: long along world y.
    let q = quaternion([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
    let pose = Pose {
        position: [1.0, 1.0, 0.0],
        orientation: q.map(|c| 3.0 * c),
    };
    let scene = Scene::new(vec![Shape::Box {
        pose,
        half_extents: [0.5, 0.1, 0.1],
    }])
    .unwrap();
    assert!(close(scene.distance([1.0, 1.7, 0.0]), 0.2));
    assert!(close(scene.distance([1.3, 1.0, 0.0]), 0.2));
    let capsule = Scene::new(vec![Shape::Capsule {
        pose: Pose {
            position: [0.0; 3],
            orientation: quaternion([1.0, 0.0, 0.0], std::f64::consts::FRAC_PI_2),
        },
        radius: 0.1,
        half_length: 0.5,
    }])
    .unwrap();
    // Axis turned from z to -y.
    assert!(close(capsule.distance([0.0, -0.9, 0.0]), 0.3));
    assert!(close(capsule.distance([0.0, 0.0, 0.9]), 0.8));
}

#[test]
fn distances_are_negative_inside_and_positive_outside() {
    let scene = Scene::new(vec![
        Shape::Sphere {
            center: [0.0; 3],
            radius: 0.3,
        },
        Shape::Box {
            pose: Pose::at([0.5, 0.0, 0.0]),
            half_extents: [0.1, 0.2, 0.3],
        },
    ])
    .unwrap();
    for p in points(2000, -1.0, 1.0, 1) {
        let in_sphere = p.iter().map(|c| c * c).sum::<f64>() < 0.09;
        let in_box = (p[0] - 0.5).abs() < 0.1 && p[1].abs() < 0.2 && p[2].abs() < 0.3;
        let d = scene.distance(p);
        assert_eq!(d < 0.0, in_sphere || in_box, "{p:?}: {d}");
    }
}

#[test]
fn the_gradient_has_unit_norm_away_from_edges() {
    let shapes = vec![
        Shape::Sphere {
            center: [0.0; 3],
            radius: 0.3,
        },
        Shape::Box {
            pose: Pose {
                position: [0.1, 0.0, 0.0],
                orientation: quaternion([0.6, 0.8, 0.0], 0.7),
            },
            half_extents: [0.2, 0.3, 0.1],
        },
        Shape::Capsule {
            pose: Pose::default(),
            radius: 0.1,
            half_length: 0.3,
        },
        Shape::Cylinder {
            pose: Pose::default(),
            radius: 0.2,
            half_height: 0.3,
        },
    ];
    for shape in shapes {
        let scene = Scene::new(vec![shape]).unwrap();
        let mut checked = 0;
        for p in points(500, -1.0, 1.0, 2) {
            // Away from edges: the distance is smooth around p (checked by its value along
            // the gradient: a kink would break linearity over 1 mm).
            let g = scene.gradient(p);
            let d = scene.distance(p);
            let step = 1e-3;
            let ahead = scene.distance(std::array::from_fn(|a| p[a] + step * g[a]));
            let behind = scene.distance(std::array::from_fn(|a| p[a] - step * g[a]));
            if (ahead + behind - 2.0 * d).abs() > 1e-9 {
                continue;
            }
            let norm = g.iter().map(|c| c * c).sum::<f64>().sqrt();
            assert!(
                (norm - 1.0).abs() < 1e-6,
                "{:?} at {p:?}: |grad| = {norm}",
                scene.shapes()[0].kind()
            );
            checked += 1;
        }
        assert!(checked > 300, "only {checked} smooth points");
    }
}

#[test]
fn a_union_is_the_minimum_and_closures_are_distances() {
    let a = Shape::Sphere {
        center: [0.0; 3],
        radius: 0.2,
    };
    let b = Shape::Sphere {
        center: [1.0, 0.0, 0.0],
        radius: 0.3,
    };
    let scene = Scene::new(vec![a.clone(), b.clone()]).unwrap();
    for p in points(100, -1.0, 2.0, 3) {
        assert_eq!(scene.distance(p), a.distance(p).min(b.distance(p)));
    }
    let empty = Scene::new(vec![]).unwrap();
    assert_eq!(empty.distance([0.0; 3]), f64::INFINITY);
    let floor = |p: [f64; 3]| p[2];
    assert_eq!(floor.distance([0.0, 0.0, 0.4]), 0.4);
    assert!((floor.gradient([0.0, 0.0, 0.4])[2] - 1.0).abs() < 1e-9);
}

#[test]
fn impossible_shapes_are_refused_by_index_and_kind() {
    let err = Scene::new(vec![
        Shape::Sphere {
            center: [0.0; 3],
            radius: 0.1,
        },
        Shape::Box {
            pose: Pose::default(),
            half_extents: [0.1, -0.1, 0.1],
        },
    ])
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "invalid shape 1 (box): half extents must be positive"
    );
    let zero_quat = Pose {
        position: [0.0; 3],
        orientation: [0.0; 4],
    };
    assert!(
        Scene::new(vec![Shape::Cylinder {
            pose: zero_quat,
            radius: 0.1,
            half_height: 0.1
        }])
        .is_err()
    );
    assert!(
        Scene::new(vec![Shape::Plane {
            normal: [0.0; 3],
            offset: 0.0
        }])
        .is_err()
    );
}
