//! The MJCF loader (`Model::from_xml_path`) on bad models, in a child process: MuJoCo's own
//! error handler may end a process, which no `catch_unwind` sees, so the cases run in a second
//! run of this test binary and the parent checks that it ended normally. Each case is refused
//! with an error naming the file, or accepted; an accepted model also steps without a panic.

mod common;

use std::process::Command;

use subdiff_badinput::{cases, feed};
use subdiff_dynamics::{ControlConfig, Model, Simulator};

const CHILD: &str = "SUBDIFF_BADINPUT_MJCF_CHILD";
const TEST: &str = "bad_models_are_refused_by_name_in_a_child_process";

#[test]
fn bad_models_are_refused_by_name_in_a_child_process() {
    if std::env::var_os(CHILD).is_some() {
        return child();
    }
    let output = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", TEST, "--nocapture", "--test-threads=1"])
        .env(CHILD, "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let last_case = stdout.lines().rev().find(|l| l.starts_with("case "));
    assert!(
        output.status.success(),
        "the child ended with {} after {last_case:?}:\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(stdout.contains("MJCF model: 2000 cases"), "{stdout}");
    print!(
        "{}",
        stdout
            .lines()
            .filter(|l| !l.starts_with("case "))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

fn child() {
    let dir = tempfile::tempdir().unwrap();
    // Paths that are not models at all.
    for path in [dir.path().join("missing.xml"), dir.path().to_path_buf()] {
        let err = Model::from_xml_path(&path, ControlConfig::default()).unwrap_err();
        assert!(
            err.to_string().contains(&path.display().to_string()),
            "{err}"
        );
    }
    let valid = std::fs::read(common::asset("models/rope.xml")).unwrap();
    let control = ControlConfig {
        substeps: 5,
        max_delta: 0.02,
    };
    let mut index = 0;
    let tally = feed(
        dir.path(),
        "case.xml",
        cases(&valid, &common::other_kinds(), common::CASES, 61),
        |path| {
            // Said before the load, so that the parent knows which case ended the process.
            println!("case {index}");
            index += 1;
            let model = Model::from_xml_path(path, control.clone()).map_err(|e| e.to_string())?;
            let mut sim = Simulator::new(&model).map_err(|e| e.to_string())?;
            for _ in 0..3 {
                // A model that diverges is refused by the step, naming the model.
                sim.step([0.01, 0.0, 0.0])
                    .map_err(|e| format!("{}: {e}", path.display()))?;
            }
            Ok(())
        },
    )
    .unwrap_or_else(|failure| panic!("MJCF: {failure}"));
    common::report("MJCF model", &tally);
}
