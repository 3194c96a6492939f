//! Model loading: errors name the file and carry MuJoCo's message.

use std::io::Write;

use subdiff_dynamics::{ControlConfig, DynamicsError, Model};

#[test]
fn a_malformed_file_gives_mujocos_message_and_the_path() {
    let mut file = tempfile::Builder::new().suffix(".xml").tempfile().unwrap();
    file.write_all(b"<mujoco><worldbody><body><geom type=\"sphere\"></body></worldbody></mujoco>")
        .unwrap();
    let err = Model::from_xml_path(file.path(), ControlConfig::default()).unwrap_err();
    let DynamicsError::Load {
        source_name,
        message,
    } = &err
    else {
        panic!("expected a load error, got {err}");
    };
    assert_eq!(source_name, &file.path().display().to_string());
    assert!(
        message.contains("XML parse error") || message.contains("Error"),
        "{message}"
    );
    assert!(err.to_string().contains(&file.path().display().to_string()));
}

#[test]
fn a_missing_file_and_a_bad_string_are_load_errors() {
    let err = Model::from_xml_path("/no/such/model.xml", ControlConfig::default()).unwrap_err();
    assert!(
        matches!(&err, DynamicsError::Load { source_name, .. } if source_name == "/no/such/model.xml"),
        "{err}"
    );
    let err = Model::from_xml_str(
        "<mujoco><worldbody><geom type=\"nosuchtype\"/></worldbody></mujoco>",
        ControlConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(&err, DynamicsError::Load { message, .. } if message.contains("nosuchtype")),
        "{err}"
    );
}

#[test]
fn a_model_without_gripper_or_keypoints_is_refused_by_name() {
    let no_gripper = r#"<mujoco><worldbody><body><freejoint/><geom size="0.1"/><site name="k0"/></body></worldbody></mujoco>"#;
    let err = Model::from_xml_str(no_gripper, ControlConfig::default()).unwrap_err();
    assert!(err.to_string().contains("no body named `gripper`"), "{err}");

    let not_mocap = r#"<mujoco><worldbody><body name="gripper"><freejoint/><geom size="0.1"/><site name="k0"/></body></worldbody></mujoco>"#;
    let err = Model::from_xml_str(not_mocap, ControlConfig::default()).unwrap_err();
    assert!(err.to_string().contains("not a mocap body"), "{err}");

    let no_keypoints = r#"<mujoco><worldbody><body name="gripper" mocap="true"/><site name="k1"/></worldbody></mujoco>"#;
    let err = Model::from_xml_str(no_keypoints, ControlConfig::default()).unwrap_err();
    assert!(err.to_string().contains("no keypoint sites"), "{err}");
}

#[test]
fn invalid_control_configs_are_refused() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models/chain.xml");
    for config in [
        ControlConfig {
            substeps: 0,
            ..Default::default()
        },
        ControlConfig {
            max_delta: f64::NAN,
            ..Default::default()
        },
        ControlConfig {
            max_delta: -0.01,
            ..Default::default()
        },
    ] {
        assert!(matches!(
            Model::from_xml_path(path, config),
            Err(DynamicsError::Config(_))
        ));
    }
}

#[test]
fn the_fingerprint_is_the_model_files_and_the_controls() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models/chain.xml");
    let xml = std::fs::read_to_string(path).unwrap();
    let load = |xml: &str, control: ControlConfig| {
        Model::from_xml_str(xml, control).unwrap().fingerprint()
    };
    let base = load(&xml, ControlConfig::default());
    assert_eq!(base.len(), 64, "{base}");
    // The same text from the file or from a string.
    let from_file = Model::from_xml_path(path, ControlConfig::default()).unwrap();
    assert_eq!(base, from_file.fingerprint());
    // Any edit of the file, or another control, is another model.
    assert_ne!(
        base,
        load(&format!("<!-- edited -->\n{xml}"), ControlConfig::default())
    );
    let slower = ControlConfig {
        max_delta: 0.01,
        ..ControlConfig::default()
    };
    assert_ne!(base, load(&xml, slower));
}
