//! Scenes as TOML files.

use std::io::Write;

use subdiff_sdf::{Pose, Scene, SdfError, Shape, SignedDistance};

#[test]
fn a_scene_round_trips_through_toml() {
    let scene = Scene::new(vec![
        Shape::Plane {
            normal: [0.0, 0.0, 1.0],
            offset: 0.0,
        },
        Shape::Box {
            pose: Pose::at([0.5, 0.0, 0.1]),
            half_extents: [0.1, 0.2, 0.1],
        },
        Shape::Capsule {
            pose: Pose::default(),
            radius: 0.02,
            half_length: 0.1,
        },
    ])
    .unwrap();
    let text = scene.to_toml_string();
    assert!(text.contains("kind = \"box\""), "{text}");
    let back = Scene::from_toml_str(&text, "scene.toml".as_ref()).unwrap();
    assert_eq!(back, scene);
}

#[test]
fn a_hand_written_file_loads_with_defaults() {
    let mut file = tempfile::NamedTempFile::new().unwrap();
    writeln!(
        file,
        "[[shapes]]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 1.0]\nradius = 0.5\n"
    )
    .unwrap();
    writeln!(file, "[[shapes]]\nkind = \"box\"\nhalf_extents = [1.0, 1.0, 1.0]\npose = {{ position = [5.0, 0.0, 0.0] }}").unwrap();
    let scene = Scene::from_toml_file(file.path()).unwrap();
    assert_eq!(scene.shapes().len(), 2);
    assert!((scene.distance([5.0, 0.0, 2.0]) - 1.0).abs() < 1e-12);
}

#[test]
fn malformed_files_name_the_file_and_the_problem() {
    let path = std::path::Path::new("scenes/bad.toml");
    let err = Scene::from_toml_str("[[shapes]]\nkind = \"torus\"\n", path).unwrap_err();
    assert!(
        matches!(&err, SdfError::Parse { path: p, .. } if p == path),
        "{err}"
    );
    assert!(
        err.to_string().starts_with("scenes/bad.toml: ") && err.to_string().contains("torus"),
        "{err}"
    );

    let err = Scene::from_toml_str(
        "[[shapes]]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = -1.0\n",
        path,
    )
    .unwrap_err();
    assert!(err.to_string().contains("radius must be positive"), "{err}");

    let err = Scene::from_toml_file("/no/such/scene.toml").unwrap_err();
    assert!(
        matches!(err, SdfError::Io { .. }) && err.to_string().starts_with("/no/such/scene.toml")
    );
}
