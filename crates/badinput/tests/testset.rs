//! The test-set loader (`TestSet::read`) on bad TOML: an error naming the file, never a panic
//! nor a hang (a NaN or far waypoint, or a huge `settle`, once made a script play for ever);
//! and the episodes of accepted sets start without a panic either.

mod common;

use subdiff_badinput::{cases, feed};
use subdiff_tasks::{RopeTask, Task, TestSet};

/// Accepted mutated sets whose first pair's episode is also built (it plays the start script).
const EPISODES: usize = 10;

#[test]
fn bad_test_sets_are_refused_by_name_and_accepted_ones_run() {
    let task = RopeTask::new().unwrap();
    let valid = std::fs::read(task.test_set_path()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut episodes = 0;
    let tally = feed(
        dir.path(),
        "case.toml",
        cases(&valid, &common::other_kinds(), common::CASES, 51),
        |path| {
            let set = TestSet::read(path, &task).map_err(|e| e.to_string())?;
            let changed = std::fs::read(path).map_err(|e| e.to_string())? != valid;
            if changed && episodes < EPISODES {
                episodes += 1;
                task.episode(&set.pairs[0])
                    .map_err(|e| format!("{}: {e}", path.display()))?;
            }
            Ok(())
        },
    )
    .unwrap_or_else(|failure| panic!("test set: {failure}"));
    common::report("test set", &tally);
    assert_eq!(
        episodes, EPISODES,
        "too few accepted changes to run episodes of"
    );
}
