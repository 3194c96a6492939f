//! The config loaders on bad TOML: the training configs (the diffuser's and the reachability
//! model's sections of `assets/configs/default.toml`), the planner config
//! (`PlannerConfig::read`) and a scene (`Scene::from_toml_file`). Each refuses with an error
//! naming the file, never a panic, and what it accepts passes its own validation.

mod common;

use std::path::Path;

use subdiff_badinput::{cases, feed};
use subdiff_planner::PlannerConfig;
use subdiff_sdf::Scene;

/// Parses `path` as a `T` and validates it, the error prefixed with the path (as the command
/// line does for training configs).
fn parse<T: serde::de::DeserializeOwned>(
    path: &Path,
    validate: impl Fn(&T) -> Result<(), String>,
) -> Result<(), String> {
    let named = |e: String| format!("{}: {e}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| named(e.to_string()))?;
    let config: T = toml::from_str(&text).map_err(|e| named(e.to_string()))?;
    validate(&config).map_err(named)
}

/// The section `name` of default.toml, as a file of its own.
fn section(name: &str) -> Vec<u8> {
    let text = std::fs::read_to_string(common::asset("configs/default.toml")).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    toml::to_string(&table[name]).unwrap().into_bytes()
}

fn run(name: &str, valid: &[u8], seed: u64, load: impl FnMut(&Path) -> Result<(), String>) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("valid.toml"), valid).unwrap();
    let tally = feed(
        dir.path(),
        "case.toml",
        cases(valid, &common::other_kinds(), common::CASES, seed),
        load,
    )
    .unwrap_or_else(|failure| panic!("{name}: {failure}"));
    common::report(name, &tally);
}

#[test]
fn bad_training_configs_are_refused_by_name_and_never_panic() {
    let valid = section("diffusion");
    let diffusion = |path: &Path| {
        parse(path, |c: &subdiff_diffusion::TrainConfig| {
            // The sizes the command line fills in from the dataset.
            let mut c = c.clone();
            c.model.unet.state_dim = 30;
            c.model.unet.global_dim = 60 + c.model.scene.feature();
            c.validate().map_err(|e| e.to_string())
        })
    };
    assert!(diffusion_valid(&valid, diffusion));
    run("diffusion training config", &valid, 41, diffusion);
    let reachability = |path: &Path| {
        parse(path, |c: &subdiff_reachability::ReachabilityConfig| {
            c.validate().map_err(|e| e.to_string())
        })
    };
    run(
        "reachability training config",
        &section("reachability"),
        42,
        reachability,
    );
}

/// Whether the unmutated section passes.
fn diffusion_valid(valid: &[u8], load: impl Fn(&Path) -> Result<(), String>) -> bool {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("valid.toml");
    std::fs::write(&path, valid).unwrap();
    load(&path).is_ok()
}

#[test]
fn bad_planner_configs_and_scenes_are_refused_by_name_and_never_panic() {
    let planner = std::fs::read(common::asset("configs/planner.toml")).unwrap();
    run("planner config", &planner, 43, |path| {
        PlannerConfig::read(path)
            .map(drop)
            .map_err(|e| e.to_string())
    });
    let scene = std::fs::read(common::asset("scenes/bench_obstacles.toml")).unwrap();
    run("scene", &scene, 44, |path| {
        Scene::from_toml_file(path)
            .map(drop)
            .map_err(|e| e.to_string())
    });
}
