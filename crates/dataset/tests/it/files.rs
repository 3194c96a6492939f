//! Files on disk: round trips, atomic writes, and clear errors for bad files.

use std::collections::HashMap;

use safetensors::tensor::{Dtype, TensorView};
use subdiff_dataset::{Dataset, DatasetError};

use crate::{K, T, dataset};

#[test]
fn a_dataset_round_trips_through_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rope.safetensors");
    let data = dataset(0..6);
    data.write(&path).unwrap();
    assert_eq!(Dataset::read(&path).unwrap(), data);
    // Written through a temporary name that does not remain.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["rope.safetensors"]);
}

#[test]
fn the_same_dataset_gives_the_same_bytes_every_time() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(0..3);
    let bytes: Vec<Vec<u8>> = (0..4)
        .map(|i| {
            let path = dir.path().join(format!("{i}.safetensors"));
            data.write(&path).unwrap();
            std::fs::read(&path).unwrap()
        })
        .collect();
    assert!(bytes.windows(2).all(|w| w[0] == w[1]));
}

/// Writes the tensors of `dataset(0..2)` with `edit` applied to (name → (dtype, shape, bytes))
/// and to the header, and returns the error of reading the file back.
fn read_edited(
    edit: impl FnOnce(&mut HashMap<String, (Dtype, Vec<usize>, Vec<u8>)>, &mut HashMap<String, String>),
) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("edited.safetensors");
    dataset(0..2).write(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let file = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let (_, metadata) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let mut header = metadata.metadata().clone().unwrap();
    let mut tensors: HashMap<_, _> = file
        .tensors()
        .into_iter()
        .map(|(name, view)| {
            (
                name,
                (view.dtype(), view.shape().to_vec(), view.data().to_vec()),
            )
        })
        .collect();
    edit(&mut tensors, &mut header);
    let views: Vec<_> = tensors
        .iter()
        .map(|(name, (dtype, shape, data))| {
            (
                name.clone(),
                TensorView::new(*dtype, shape.clone(), data).unwrap(),
            )
        })
        .collect();
    std::fs::write(&path, safetensors::serialize(views, Some(header)).unwrap()).unwrap();
    let err = Dataset::read(&path).unwrap_err();
    assert!(
        matches!(&err, DatasetError::File { path: p, .. } if p == &path),
        "{err}"
    );
    err.to_string()
}

#[test]
fn bad_files_are_refused_with_the_file_and_the_problem() {
    let err = read_edited(|_, header| {
        header.insert("format_version".into(), "9".into());
    });
    assert!(
        err.contains("format version 9; this build reads version 2"),
        "{err}"
    );

    let err = read_edited(|tensors, _| {
        tensors.remove("actions");
    });
    assert!(err.ends_with("missing tensor `actions`"), "{err}");

    let err = read_edited(|tensors, _| {
        let (_, shape, data) = tensors.get_mut("gripper").unwrap();
        *shape = vec![2, T, 3];
        data.truncate(2 * T * 3 * 4);
    });
    assert!(
        err.contains("gripper has shape [2, 4, 3], expected [2, 5, 3]"),
        "{err}"
    );

    let err = read_edited(|tensors, _| {
        let (_, _, data) = tensors.get_mut("keypoints").unwrap();
        data[8..12].copy_from_slice(&f32::NAN.to_le_bytes());
    });
    assert!(
        err.contains("keypoints holds a non-finite value at flat index 2"),
        "{err}"
    );

    let err = read_edited(|tensors, _| {
        let (_, _, data) = tensors.get_mut("obstacle_count").unwrap();
        data[..8].copy_from_slice(&2i64.to_le_bytes()); // trajectory 0 has no obstacle rows
    });
    assert!(err.contains("disagrees with obstacle_count 2"), "{err}");

    let err = read_edited(|tensors, _| {
        let (dtype, _, _) = tensors.get_mut("keypoints").unwrap();
        *dtype = Dtype::I32;
    });
    assert!(err.contains("expected F32"), "{err}");

    let err = read_edited(|_, header| {
        header.insert("keypoint_names".into(), "k0,k1".into());
    });
    assert!(
        err.contains("expected [N, T+1 >= 2, 2, 3]"),
        "{err} (K = {K})"
    );
}

#[test]
fn files_that_are_not_datasets_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.safetensors");
    std::fs::write(&garbage, b"definitely not a tensor file").unwrap();
    let err = Dataset::read(&garbage).unwrap_err().to_string();
    assert!(
        err.starts_with(&garbage.display().to_string()) && err.contains("not a safetensors file"),
        "{err}"
    );
    let missing = dir.path().join("missing.safetensors");
    assert!(matches!(
        Dataset::read(&missing),
        Err(DatasetError::Io { .. })
    ));
}
