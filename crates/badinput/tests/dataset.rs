//! The dataset loader (`Dataset::read`) on bad files: a clear error naming the file, never a
//! panic.

mod common;

use subdiff_badinput::{cases, feed};
use subdiff_dataset::Dataset;

#[test]
fn bad_dataset_files_are_refused_by_name_and_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.safetensors");
    common::small_dataset(&real);
    let valid = std::fs::read(&real).unwrap();
    let tally = feed(
        dir.path(),
        "case.safetensors",
        cases(&valid, &common::other_kinds(), common::CASES, 11),
        |path| Dataset::read(path).map(drop).map_err(|e| e.to_string()),
    )
    .unwrap();
    common::report("dataset", &tally);
    assert_eq!(tally.total(), common::CASES);
}
