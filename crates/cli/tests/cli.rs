//! The `subdiff` binary end to end, at toy sizes: collect, merge, train (and resume), sample,
//! eval, and one clear error for bad input.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::{subdiff_with_env, text};

fn subdiff(args: &[&str], dir: &Path) -> Output {
    subdiff_with_env(args, dir, &[])
}

/// Runs subdiff with its standard output a pipe whose reader has gone (`subdiff … | head -0`).
fn subdiff_into_closed_pipe(args: &[&str]) -> Output {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let mut child = Command::new(env!("CARGO_BIN_EXE_subdiff"))
        .args(args)
        .current_dir(root)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("subdiff starts");
    drop(child.stdout.take());
    child.wait_with_output().expect("subdiff ends")
}

#[test]
fn collect_merge_train_and_resume_on_a_toy_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).display().to_string();
    for shard in ["0/2", "1/2"] {
        let out = path(&format!("shard{}.safetensors", &shard[..1]));
        let run = subdiff(
            &[
                "collect",
                "--task",
                "rope",
                "--episodes",
                "12",
                "--steps",
                "20",
                "--shard",
                shard,
                "--out",
                &out,
            ],
            dir.path(),
        );
        assert!(run.status.success(), "{}", text(&run));
        assert!(text(&run).contains("coverage"), "{}", text(&run));
    }
    let merged = path("rope.safetensors");
    let run = subdiff(
        &[
            "merge",
            "--out",
            &merged,
            &path("shard0.safetensors"),
            &path("shard1.safetensors"),
        ],
        dir.path(),
    );
    assert!(text(&run).contains("12 trajectories"), "{}", text(&run));

    let run_dir = path("run");
    let train = [
        "train",
        "--task",
        "rope",
        "--config",
        "assets/configs/quick.toml",
        "--dataset",
        &merged,
        "--out",
        &run_dir,
    ];
    let run = subdiff(&train, dir.path());
    assert!(run.status.success(), "{}", text(&run));
    assert!(text(&run).contains("precision"), "{}", text(&run));
    assert!(dir.path().join("run/reachability/checkpoint.toml").exists());
    assert!(dir.path().join("run/reachability/losses.csv").exists());
    assert!(dir.path().join("run/diffuser/checkpoint.toml").exists());
    for stage in ["reachability", "diffuser"] {
        let png = std::fs::read(dir.path().join(format!("run/{stage}/losses.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "{stage}: not a PNG");
    }
    assert_eq!(
        std::fs::read_to_string(dir.path().join("run/diffuser/losses.csv"))
            .unwrap()
            .lines()
            .count(),
        1 + 30
    );
    let again = subdiff(&train, dir.path());
    assert!(
        text(&again).contains("resuming") && text(&again).contains("at step 300"),
        "{}",
        text(&again)
    );
    // More steps continue the run; another config is refused.
    let quick = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/configs/quick.toml"),
    )
    .unwrap();
    let longer = path("longer.toml");
    std::fs::write(&longer, quick.replace("steps = 30\n", "steps = 35\n")).unwrap();
    let other = path("other.toml");
    std::fs::write(&other, quick.replace("batch_size = 8", "batch_size = 9")).unwrap();
    let with_config = |config: &str| {
        let mut args = train.to_vec();
        args[4] = config;
        subdiff(&args, dir.path())
    };
    let run = with_config(&longer);
    assert!(run.status.success(), "{}", text(&run));
    let csv = std::fs::read_to_string(dir.path().join("run/diffuser/losses.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 35);
    let run = with_config(&other);
    assert!(!run.status.success());
    assert!(text(&run).contains("another config"), "{}", text(&run));
    // The scene encoders: a run of its own, with the task's grid and cloud; the plain run
    // does not resume as one.
    let mut with_scene = train.to_vec();
    with_scene.extend(["--scene", "local"]);
    let run = subdiff(&with_scene, dir.path());
    assert!(text(&run).contains("another config"), "{}", text(&run));
    let scene_dir = path("run-scene");
    with_scene[8] = &scene_dir;
    with_scene[10] = "both";
    let run = subdiff(&with_scene, dir.path());
    assert!(run.status.success(), "{}", text(&run));
    assert!(
        text(&run).contains("scene features: global and local"),
        "{}",
        text(&run)
    );
    let saved =
        std::fs::read_to_string(dir.path().join("run-scene/diffuser/checkpoint.toml")).unwrap();
    assert!(
        saved.contains("[config.model.scene.global.volume]")
            && saved.contains("[config.model.scene.local.cloud]"),
        "{saved}"
    );

    // Subgoal quality on held-out trajectories, and one clear error for a run that is not
    // there.
    let quality = path("quality.json");
    let sample = |run: &str| {
        let args = [
            "sample",
            "--task",
            "rope",
            "--run",
            run,
            "--dataset",
            &merged,
            "--truncations",
            "3",
            "--chains",
            "2",
            "--clip",
            "2",
            "--out",
            &quality,
        ];
        subdiff(&args, dir.path())
    };
    let run = sample(&scene_dir);
    assert!(run.status.success(), "{}", text(&run));
    let run = sample(&run_dir);
    assert!(run.status.success(), "{}", text(&run));
    assert!(text(&run).contains("straight line"), "{}", text(&run));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&quality).unwrap()).unwrap();
    assert_eq!(json["truncations"], 3);
    for row in ["diffuser", "straight_line"] {
        let error = json[row]["mean"]["error_cm"].as_f64().unwrap();
        assert!(error.is_finite() && error > 0.0, "{row}: {error}");
        assert!(json[row]["best_error_cm"].as_f64().unwrap() <= error + 1e-9);
    }
    let run = sample(&path("no-such-run"));
    assert!(!run.status.success());
    let message = text(&run);
    assert!(
        message.contains("no-such-run") && message.lines().count() <= 2,
        "{message}"
    );

    // The inference export: smaller than the run (no moments), with its provenance.
    let export = path("export");
    let export_method = |method: &str| {
        let trained_with =
            format!("subdiff train --method {method} --config assets/configs/quick.toml");
        let args = [
            "export",
            "--task",
            "rope",
            "--method",
            method,
            "--run",
            &run_dir,
            "--trained-with",
            &trained_with,
            "--config",
            "assets/configs/quick.toml",
            "--out",
            &export,
        ];
        subdiff(&args, dir.path())
    };
    let run = export_method("subgoal-diffuser");
    assert!(run.status.success(), "{}", text(&run));
    let size = |p: String| std::fs::metadata(p).unwrap().len();
    for stage in ["diffuser", "reachability"] {
        let exported = size(format!("{export}/{stage}/tensors.safetensors"));
        let trained = size(format!("{run_dir}/{stage}/tensors.safetensors"));
        assert!(
            3 * exported < 2 * trained,
            "{stage}: {exported} of {trained} bytes"
        );
    }
    let provenance = std::fs::read_to_string(format!("{export}/provenance.toml")).unwrap();
    assert!(provenance.contains("quick.toml") && provenance.contains("commit"));
    let level = subdiff_nn::KernelLevel::detect().name();
    assert!(
        provenance.contains(&format!("kernels = \"{level}\"")),
        "{provenance}"
    );

    // The Subgoal Diffuser in closed loop with the exported (toy) models, two seeds per pair:
    // a chain at steps 0 and 10, each episode kept with its picture.
    let out = path("eval");
    let eval = [
        "eval",
        "--task",
        "rope",
        "--method",
        "subgoal-diffuser",
        "--models",
        &export,
        "--only",
        "hairpin",
        "--steps",
        "12",
        "--seeds",
        "0,1",
        "--out",
        &out,
    ];
    let run = subdiff(&eval, dir.path());
    assert!(run.status.success(), "{}", text(&run));
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("eval/results.json")).unwrap())
            .unwrap();
    assert_eq!(results["method"], "subgoal-diffuser");
    assert_eq!(
        results["pairs"][0]["per_seed_cm"].as_array().unwrap().len(),
        2
    );
    let episodes: Vec<String> = std::fs::read_dir(dir.path().join("eval/episodes"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(episodes.iter().filter(|n| n.ends_with(".svg")).count(), 2);
    let kept = episodes.iter().find(|n| n.ends_with(".json")).unwrap();
    let record: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.path().join("eval/episodes").join(kept)).unwrap(),
    )
    .unwrap();
    let steps = record["record"]["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 12);
    let generated: Vec<usize> = (0..12)
        .filter(|&t| !steps[t]["generation"].is_null())
        .collect();
    assert_eq!(generated, [0, 10]);

    // Each baseline on the same trajectories: trained alone, exported beside the Subgoal
    // Diffuser's models with its own provenance, and in closed loop.
    for (method, shape, step) in [
        (
            "diffusion-policy",
            "chunks of 16 actions (8 executed) after 2 observations",
            "policy_step = 30",
        ),
        (
            "decision-diffuser",
            "plans of 20 states replanned every 10 steps",
            "decision_step = 30",
        ),
    ] {
        let mut args = train.to_vec();
        args.extend(["--method", method]);
        let run = subdiff(&args, dir.path());
        let said = text(&run);
        assert!(run.status.success(), "{said}");
        assert!(said.contains(shape), "{said}");
        assert!(!said.contains("precision"), "trains {method} alone: {said}");
        assert!(dir.path().join(format!("run/{method}/losses.png")).exists());
        let run = export_method(method);
        assert!(run.status.success(), "{}", text(&run));
        let own = std::fs::read_to_string(format!("{export}/{method}/provenance.toml")).unwrap();
        assert!(
            own.contains(step) && !own.contains("diffuser_step"),
            "{own}"
        );
        let theirs = std::fs::read_to_string(format!("{export}/provenance.toml")).unwrap();
        assert!(theirs.contains("diffuser_step"), "{theirs}");
        let out = path(&format!("eval-{method}"));
        let mut eval = eval.to_vec();
        eval[4] = method;
        eval[14] = &out;
        let run = subdiff(&eval, dir.path());
        assert!(run.status.success(), "{}", text(&run));
        let results: serde_json::Value =
            serde_json::from_slice(&std::fs::read(format!("{out}/results.json")).unwrap()).unwrap();
        assert_eq!(results["method"], method);
        assert!(results["mean_cm"].as_f64().unwrap().is_finite());
    }
    // The Decision Diffuser planned at steps 0 and 10, the plan's states after the current one
    // kept as its chain.
    let episodes = dir.path().join("eval-decision-diffuser/episodes");
    let kept = std::fs::read_dir(&episodes)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "json"))
        .unwrap();
    let record: serde_json::Value = serde_json::from_slice(&std::fs::read(kept).unwrap()).unwrap();
    let steps = record["record"]["steps"].as_array().unwrap();
    let planned: Vec<usize> = (0..12)
        .filter(|&t| !steps[t]["generation"].is_null())
        .collect();
    assert_eq!(planned, [0, 10]);
    assert_eq!(
        steps[0]["generation"]["chain"].as_array().unwrap().len(),
        19
    );
}

#[test]
fn a_kernel_level_this_build_does_not_run_is_refused_before_any_work() {
    use subdiff_nn::KernelLevel;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out").display().to_string();
    let here = KernelLevel::detect();
    let other = match here {
        KernelLevel::X86V4 => KernelLevel::X86V3,
        _ => KernelLevel::X86V4,
    }
    .name();
    let commands: [&[&str]; 5] = [
        &["train", "--task", "rope", "--out", &out],
        &["eval", "--task", "rope", "--steps", "1", "--out", &out],
        &["sample", "--task", "rope", "--out", &out],
        &["demo", "--steps", "1", "--out", &out],
        &["table", "--quick", "--out", &out],
    ];
    for command in commands {
        let by_flag = [command, &["--kernels", other]].concat();
        let level = Path::new(other);
        for run in [
            subdiff(&by_flag, dir.path()),
            subdiff_with_env(command, dir.path(), &[("SUBDIFF_KERNELS", level)]),
        ] {
            let message = text(&run);
            assert!(!run.status.success(), "{command:?}: {message}");
            assert!(
                message.contains(&format!("--kernels {other}")) && message.lines().count() == 1,
                "{command:?}: {message}"
            );
            if other == "x86-64-v4" && !KernelLevel::avx512_built() {
                assert!(message.contains("`avx512`"), "{message}");
            }
        }
        assert!(!Path::new(&out).exists(), "{command:?} wrote {out}");
    }
    // A report runs no kernel: it shows any level's rows.
    let run = subdiff(
        &["table", "--report-only", "--kernels", other, "--out", &out],
        dir.path(),
    );
    assert!(run.status.success(), "{}", text(&run));
}

#[test]
fn the_demo_runs_ours_on_either_task_and_writes_its_plots_and_page() {
    let dir = tempfile::tempdir().unwrap();
    for (task, pair) in [("rope", "`s-shape`"), ("notebook", "`pick-lay-close-0`")] {
        let out = dir.path().join(task);
        let args = ["demo", "--task", task, "--steps", "3", "--out"];
        let run = subdiff(
            &[&args[..], &[&out.display().to_string()]].concat(),
            dir.path(),
        );
        assert!(run.status.success(), "{}", text(&run));
        let said = text(&run);
        assert!(said.contains(&format!("{task} pair {pair}")), "{said}");
        assert!(
            said.contains("subgoal-diffuser with MPPI's K = 80, H = 10"),
            "{said}"
        );
        for file in [
            "results.json",
            "distances.csv",
            "plot.svg",
            "episode.svg",
            "report.html",
        ] {
            assert!(out.join(file).exists(), "{task}: {file}");
        }
        let csv = std::fs::read_to_string(out.join("distances.csv")).unwrap();
        assert_eq!(
            csv.lines().count(),
            1 + 4,
            "{task}: header, start and 3 steps"
        );
    }
    let run = subdiff(
        &["demo", "--task", "notebook", "--pair", "circle"],
        dir.path(),
    );
    assert!(!run.status.success());
    assert!(
        text(&run).contains("no notebook pair named `circle`"),
        "{}",
        text(&run)
    );
}

#[test]
fn eval_writes_its_reports_and_bad_input_is_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval").display().to_string();
    let run = subdiff(
        &[
            "eval", "--task", "rope", "--only", "hairpin", "--steps", "3", "--out", &out,
        ],
        dir.path(),
    );
    assert!(run.status.success(), "{}", text(&run));
    for file in ["results.json", "distances.csv", "plot.svg", "report.html"] {
        assert!(dir.path().join("eval").join(file).exists(), "{file}");
    }
    let csv = std::fs::read_to_string(dir.path().join("eval/distances.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4); // header, start and 3 steps
    let plot = std::fs::read_to_string(dir.path().join("eval/plot.svg")).unwrap();
    assert!(plot.contains("goal (top view)") && plot.contains("final keypoints"));
    // The rope has no obstacles to measure against.
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("eval/results.json")).unwrap())
            .unwrap();
    assert!(results.get("obstacles").is_none() && results["pairs"][0].get("obstacles").is_none());

    // The notebook's are measured alone: its gripper starts clear of them, and MPPI plans no
    // subgoals.
    let boxes = dir.path().join("boxes").display().to_string();
    let pairs = subdiff_tasks::assets_dir().join("testsets/notebook-obstacles.toml");
    let run = subdiff(
        &[
            "eval",
            "--task",
            "notebook",
            "--pairs",
            &pairs.display().to_string(),
            "--only",
            "obstacles-7",
            "--steps",
            "2",
            "--out",
            &boxes,
        ],
        dir.path(),
    );
    assert!(run.status.success(), "{}", text(&run));
    // The report page holds the episode's data, the obstacles' footprints among it.
    let page = std::fs::read_to_string(dir.path().join("boxes/report.html")).unwrap();
    let data = page
        .split_once("const DATA = ")
        .and_then(|(_, rest)| rest.split_once(";\n"))
        .unwrap()
        .0;
    let data: serde_json::Value = serde_json::from_str(data).unwrap();
    let episode = &data["episodes"][0];
    assert_eq!(episode["name"], "obstacles-7");
    assert_eq!(episode["trajectory"].as_array().unwrap().len(), 3);
    assert!(!episode["obstacles"].as_array().unwrap().is_empty());
    assert!(!page.contains("/*DATA*/") && !page.contains("http"));
    assert!(
        text(&run).contains("against the obstacles alone: the gripper entered one in 0 of 1"),
        "{}",
        text(&run)
    );
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("boxes/results.json")).unwrap())
            .unwrap();
    let measured = &results["pairs"][0]["obstacles"][0];
    assert!(measured["gripper_clearance"].as_f64().unwrap() > 0.03);
    assert_eq!(measured["subgoal_keypoints"], 0);
    assert_eq!(results["obstacles"]["episodes"], 1);

    // A closed standard output ends the output, never the evaluation.
    let piped = dir.path().join("piped").display().to_string();
    let run = subdiff_into_closed_pipe(&[
        "eval", "--task", "rope", "--only", "hairpin", "--steps", "3", "--out", &piped,
    ]);
    assert!(run.status.success(), "{}", text(&run));
    assert!(dir.path().join("piped/results.json").exists());

    let bad = dir.path().join("bad.toml");
    let bad_pairs = [
        "eval",
        "--task",
        "rope",
        "--pairs",
        &bad.display().to_string(),
    ]
    .map(String::from);
    let eval_bad = || subdiff(&bad_pairs.each_ref().map(String::as_str), dir.path());
    std::fs::write(&bad, "task = \"rope\"\npairs = 3\n").unwrap();
    let run = eval_bad();
    assert!(!run.status.success());
    let message = text(&run);
    assert!(
        message.starts_with("error: ")
            && message.contains("bad.toml")
            && message.contains("expected a sequence")
            && message.matches("error:").count() == 1,
        "{message}"
    );

    // A thread count that would take a minute to start is refused at once.
    let run = subdiff(
        &["eval", "--task", "rope", "--threads", "100000"],
        dir.path(),
    );
    assert_eq!(run.status.code(), Some(2), "{}", text(&run));
    assert!(text(&run).contains("at most 1024"), "{}", text(&run));

    // A script that would play for ever (it ran the machine out of memory) is refused on read.
    let rope = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/testsets/rope.toml"),
    )
    .unwrap();
    std::fs::write(
        &bad,
        rope.replacen("settle = 20", "settle = 100000000000", 1),
    )
    .unwrap();
    let run = eval_bad();
    let message = text(&run);
    assert!(!run.status.success(), "{message}");
    assert!(
        message.contains("bad.toml") && message.contains("limit of 200 control steps"),
        "{message}"
    );
}

#[test]
fn a_small_dataset_trains_and_bad_config_values_are_refused_before_any_stage() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).display().to_string();
    let data = path("small.safetensors");
    let collect = [
        "collect",
        "--task",
        "rope",
        "--episodes",
        "3",
        "--steps",
        "12",
        "--out",
        &data,
    ];
    let run = subdiff(&collect, dir.path());
    assert!(run.status.success(), "{}", text(&run));

    // Fewer trajectories than the holdout period (10): the last one is held out.
    let train_args = |config: &str, out: &str| {
        [
            "train",
            "--task",
            "rope",
            "--config",
            config,
            "--dataset",
            &data,
            "--out",
            out,
        ]
        .map(String::from)
    };
    let train = |config: &str, out: &str| {
        subdiff(
            &train_args(config, out).each_ref().map(String::as_str),
            dir.path(),
        )
    };
    let run = train("assets/configs/quick.toml", &path("run"));
    assert!(run.status.success(), "{}", text(&run));
    assert!(text(&run).contains("precision"), "{}", text(&run));

    // A closed standard output ends the output, never the training.
    let piped = train_args("assets/configs/quick.toml", &path("piped"));
    let run = subdiff_into_closed_pipe(&piped.each_ref().map(String::as_str));
    assert!(run.status.success(), "{}", text(&run));
    assert!(dir.path().join("piped/diffuser/checkpoint.toml").exists());

    // Values that would fail deep in the diffuser's stage are refused first, with the file.
    let quick = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/configs/quick.toml"),
    )
    .unwrap();
    for (from, to, problem) in [
        ("batch_size = 8", "batch_size = 0", "batch_size"),
        ("steps = 20", "steps = 0", "steps (K)"),
        (
            "checkpoint_every = 100",
            "checkpoint_every = 0",
            "checkpoint_every",
        ),
    ] {
        let config = path("bad.toml");
        assert!(quick.contains(from), "quick.toml changed: {from}");
        std::fs::write(&config, quick.replace(from, to)).unwrap();
        let out = path("bad-run");
        let run = train(&config, &out);
        let message = text(&run);
        assert!(!run.status.success(), "{message}");
        assert!(
            message.starts_with("error: ")
                && message.contains("bad.toml")
                && message.contains(problem),
            "{message}"
        );
        assert!(
            !dir.path().join("bad-run/reachability").exists(),
            "a stage started: {message}"
        );
    }
}

/// Copies `from` into `to` recursively.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

#[test]
fn eval_reuses_exactly_the_episodes_whose_key_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = dir.path().join("eval").display().to_string();
    // A copy of the assets whose rope model and models can be changed.
    let assets = dir.path().join("assets");
    copy_tree(&root.join("assets"), &assets);
    let eval_method = |method: &str, extra: &[&str]| {
        let mut args = vec![
            "eval", "--task", "rope", "--method", method, "--only", "hairpin", "--steps", "2",
            "--out", &out,
        ];
        args.extend_from_slice(extra);
        let run = subdiff_with_env(&args, dir.path(), &[("SUBDIFF_ASSETS", &assets)]);
        assert!(run.status.success(), "{}", text(&run));
        text(&run)
    };
    let eval = |extra: &[&str]| eval_method("subgoal-diffuser", extra);
    let reused =
        |output: &str| output.contains("1 of 1 episodes kept") && output.contains("(kept)");

    let first = eval(&[]);
    assert!(!reused(&first), "{first}");
    let again = eval(&[]);
    assert!(reused(&again), "{again}");
    let results = |output: &str| {
        output
            .lines()
            .find(|l| l.contains("min distance"))
            .map(|l| l.split(" (").next().unwrap().to_string())
    };
    assert_eq!(results(&first), results(&again), "{first}\n{again}");

    // Each part of the key, changed alone, recomputes the episode (and the next run reuses it).
    let config = dir.path().join("planner.toml");
    std::fs::write(&config, "[mppi]\ntemperature = 0.001\n").unwrap();
    let config = config.display().to_string();
    let changed = eval(&["--config", &config]);
    assert!(!reused(&changed), "a new config: {changed}");
    assert!(reused(&eval(&["--config", &config])));

    let method = eval_method("straight-line", &["--config", &config]);
    assert!(!reused(&method), "another method: {method}");

    let diffuser = assets.join("checkpoints/rope/diffuser/checkpoint.toml");
    let mut toml = std::fs::read_to_string(&diffuser).unwrap();
    toml.push_str("\n# retrained\n");
    std::fs::write(&diffuser, toml).unwrap();
    let models = eval(&["--config", &config]);
    assert!(!reused(&models), "another checkpoint: {models}");

    // Another simulation model: MPPI's kept episode is recomputed, and the shipped models,
    // trained on the old one, are refused.
    assert!(!reused(&eval_method("mppi", &["--config", &config])));
    assert!(reused(&eval_method("mppi", &["--config", &config])));
    let rope = assets.join("models/rope.xml");
    let xml = std::fs::read_to_string(&rope).unwrap();
    let damped = xml.replacen("damping=\"0.002\"", "damping=\"0.003\"", 1);
    std::fs::write(&rope, damped).unwrap();
    let model = eval_method("mppi", &["--config", &config]);
    assert!(!reused(&model), "another model: {model}");
    let args = [
        "eval",
        "--task",
        "rope",
        "--method",
        "subgoal-diffuser",
        "--steps",
        "1",
    ];
    let run = subdiff_with_env(&args, dir.path(), &[("SUBDIFF_ASSETS", &assets)]);
    assert!(!run.status.success());
    assert!(
        text(&run).contains("made on another rope model"),
        "{}",
        text(&run)
    );
    std::fs::write(&rope, &xml).unwrap();

    let task = subdiff_tasks::RopeTask::new().unwrap();
    let mut set = subdiff_tasks::TestSet::read(assets.join("testsets/rope.toml"), &task).unwrap();
    for pair in &mut set.pairs {
        pair.goal_script.settle += 1;
    }
    let pairs = dir.path().join("pairs.toml");
    set.write(&pairs).unwrap();
    let pair = eval(&["--config", &config, "--pairs", &pairs.display().to_string()]);
    assert!(!reused(&pair), "another pair: {pair}");
}

#[test]
fn datasets_and_models_are_refused_for_another_task() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir
        .path()
        .join("notebook.safetensors")
        .display()
        .to_string();
    let collect = [
        "collect",
        "--task",
        "notebook",
        "--episodes",
        "2",
        "--steps",
        "3",
        "--out",
        &data,
    ];
    let run = subdiff(&collect, dir.path());
    assert!(run.status.success(), "{}", text(&run));
    let out = dir.path().join("run").display().to_string();
    let train = [
        "train",
        "--task",
        "rope",
        "--dataset",
        &data,
        "--out",
        &out,
        "--config",
        "assets/configs/quick.toml",
    ];
    // One error naming the file made for the notebook, and nothing started.
    let refused = |args: &[&str], file: &str| {
        let run = subdiff(args, dir.path());
        let message = text(&run);
        assert!(!run.status.success(), "{message}");
        assert!(
            message.contains(file) && message.contains("made for the `notebook` task, not `rope`"),
            "{message}"
        );
    };
    refused(&train, "notebook.safetensors");
    assert!(!dir.path().join("run").exists());

    let eval = [
        "eval",
        "--task",
        "rope",
        "--method",
        "subgoal-diffuser",
        "--models",
        "assets/checkpoints/notebook",
        "--steps",
        "1",
    ];
    refused(&eval, "assets/checkpoints/notebook/diffuser");
}

#[test]
fn output_paths_are_checked_before_the_work_and_each_cause_is_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file");
    std::fs::write(&file, "").unwrap();
    let folder = dir.path().join("folder");
    std::fs::create_dir(&folder).unwrap();
    let (file, folder) = (file.display().to_string(), folder.display().to_string());
    let inside_file = format!("{file}/quality.json");
    let failure = |args: &[&str]| {
        let run = subdiff(args, dir.path());
        assert!(!run.status.success(), "{}", text(&run));
        let message = text(&run);
        assert_eq!(message.matches("error:").count(), 1, "{message}");
        message
    };
    // A tracked test set is not overwritten without --force.
    let message = failure(&["testset", "--task", "rope"]);
    assert!(
        message.contains("rope.toml exists") && message.contains("--force"),
        "{message}"
    );
    let message = failure(&["demo", "--out", &file]);
    assert!(
        message.contains(&file) && !message.contains("steps ("),
        "{message}"
    );
    let collect = [
        "collect",
        "--task",
        "rope",
        "--episodes",
        "2",
        "--steps",
        "3",
    ];
    let message = failure(&[&collect[..], &["--out", &folder]].concat());
    assert!(message.contains("a folder; --out takes"), "{message}");
    let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(leftovers, 2, "collect left files behind");
    let message = failure(&[&collect[..], &["--chunk-size", "0", "--out", &file]].concat());
    assert!(message.contains("--chunk-size"), "{message}");
    let sample = [
        "sample",
        "--task",
        "rope",
        "--run",
        "assets/checkpoints/rope",
    ];
    let message = failure(&[&sample[..], &["--out", &inside_file]].concat());
    assert!(message.contains(&file), "{message}");
    let message = failure(&[&sample[..], &["--chains", "0"]].concat());
    assert!(message.contains("--chains must be at least 1"), "{message}");
    let message = failure(&[
        "train",
        "--task",
        "rope",
        "--dataset",
        "/nowhere.safetensors",
    ]);
    assert_eq!(message.matches("No such file").count(), 1, "{message}");
}

#[test]
fn table_shards_merge_into_the_single_runs_table_and_reruns_reuse_the_rows() {
    let dir = tempfile::tempdir().unwrap();
    // The smoke test CI runs: Table 1's methods on both tasks, one pair, a few steps.
    let quick = dir.path().join("quick");
    let runs = dir.path().join("runs-quick");
    let run = subdiff_with_env(
        &["table", "--quick", "--out", &quick.display().to_string()],
        dir.path(),
        &[("SUBDIFF_RUNS", &runs)],
    );
    assert!(run.status.success(), "{}", text(&run));
    let table = std::fs::read_to_string(quick.join("table.md")).unwrap();
    for expected in [
        "| Ours (Subgoal Diffuser) |",
        "| MPPI |",
        "| Ours w/o subgoal redistribution |",
        "| Diffusion Policy |",
        "| Decision Diffuser |",
        "| Ours w/o coarse-to-fine |",
        "| Ours w/ fixed # subgoals + fixed horizon |",
        "| Ours w/ fixed # subgoals + receding horizon |",
        "2.2 ± 0.9",
        "10 ± 6",
        "7.6 ± 1.7",
        "2.5 ± 0.7",
        "3.1 ± 4.0",
        "2.4 ± 3.4",
        "3.4 ± 1.8",
        "56 ± 9",
    ] {
        assert!(table.contains(expected), "{expected}: {table}");
    }
    // Each paper number in its own row, in its task's column; and a computed cell against the
    // row file it came from (one pair, one seed: its minimum distance, no spread).
    let authored = table
        .split("## The authored pairs")
        .nth(1)
        .unwrap_or_else(|| panic!("no authored table: {table}"));
    let columns = |label: &str| -> Vec<String> {
        let line = authored
            .lines()
            .find(|l| l.starts_with(&format!("| {label} |")))
            .unwrap_or_else(|| panic!("no row {label}: {table}"));
        line.split('|').map(|c| c.trim().to_string()).collect()
    };
    // | label | rope: mean | CI | − Ours | paper | notebook: mean | CI | − Ours | paper |
    for (label, rope, notebook) in [
        ("Ours (Subgoal Diffuser)", "2.2 ± 0.9", "1.6 ± 2.4"),
        ("MPPI", "6.3 ± 5.4", "3.1 ± 4.0"),
        ("Decision Diffuser", "7.6 ± 1.7", "56 ± 9"),
        (
            "Ours w/ fixed # subgoals + receding horizon",
            "3.4 ± 1.8",
            "3.1 ± 4.0",
        ),
        ("Ours w/o subgoal redistribution", "2.6 ± 0.8", "2.4 ± 3.4"),
    ] {
        let cells = columns(label);
        assert_eq!(
            (cells[5].as_str(), cells[9].as_str()),
            (rope, notebook),
            "{label}"
        );
    }
    let rows = std::fs::read_to_string(quick.join("rope/authored/mppi/seed0.csv")).unwrap();
    let min: f64 = rows
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let cell = &columns("MPPI")[2];
    assert!(
        cell.starts_with(&format!("{min:.2} ± 0.00 (")),
        "{cell} from {rows}"
    );
    assert!(quick.join("table-authored.png").exists());
    for row in [
        "notebook/authored/subgoal-diffuser/seed0.csv",
        "rope/authored/diffusion-policy/seed0.csv",
        "notebook/authored/diffusion-policy/seed0.csv",
        "rope/authored/decision-diffuser/seed0.csv",
        "rope/authored/no-coarse-to-fine/seed0.csv",
        "rope/authored/fixed-horizon/seed0.csv",
        "rope/authored/receding-horizon/seed0.csv",
        "notebook/authored/decision-diffuser/seed0.csv",
        "notebook/authored/fixed-horizon/seed0.csv",
        "notebook/authored/no-coarse-to-fine/seed0.csv",
        "notebook/authored/receding-horizon/seed0.csv",
    ] {
        assert!(quick.join(row).exists(), "{row}");
    }
    // The account of Ours' notebook episode: its line, its placement counted; a folder that
    // is not there is one error naming it.
    let episodes = runs.join("table/notebook-authored-subgoal-diffuser/episodes");
    let account = subdiff(&["account", episodes.to_str().unwrap()], dir.path());
    assert!(account.status.success(), "{}", text(&account));
    let lines = String::from_utf8_lossy(&account.stdout).into_owned();
    assert!(
        lines.contains("| pick-lay-close-0-seed2000-steps3 |"),
        "{lines}"
    );
    assert!(lines.contains("off the table: 1 of 1"), "{lines}");
    // The steps that followed the goal alone, of the episode's three, then the hinge at its
    // first step (an angle in degrees).
    let line = lines
        .lines()
        .find(|l| l.contains("pick-lay-close-0"))
        .unwrap();
    let cells: Vec<&str> = line.split(" | ").collect();
    assert!(cells[cells.len() - 2].ends_with(" of 3"), "{line}");
    let hinge = cells[cells.len() - 1].trim_end_matches(" |");
    assert!(
        hinge
            .parse::<f64>()
            .is_ok_and(|h| (0.0..=180.0).contains(&h)),
        "{line}"
    );
    let missing = subdiff(&["account", "no-such-folder"], dir.path());
    assert!(!missing.status.success());
    assert!(
        text(&missing).contains("no-such-folder"),
        "{}",
        text(&missing)
    );

    // Four units of work (two methods × two seeds) at once, and in two shards as separate
    // processes, each with its own kept episodes: the same rows and the same table.
    let options = [
        "table",
        "--tasks",
        "rope",
        "--only",
        "circle,hairpin",
        "--methods",
        "mppi,straight-line",
        "--seeds",
        "0,1",
        "--steps",
        "2",
        "--out",
    ];
    let folder = |name: &str| dir.path().join(name);
    let with = |out: &Path, extra: &[&str]| -> Vec<String> {
        let mut args: Vec<String> = options.iter().map(|s| s.to_string()).collect();
        args.push(out.display().to_string());
        args.extend(extra.iter().map(|s| s.to_string()));
        args
    };
    let single = folder("single");
    let args = with(&single, &[]);
    let run = subdiff_with_env(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        dir.path(),
        &[("SUBDIFF_RUNS", &folder("runs-single"))],
    );
    assert!(run.status.success(), "{}", text(&run));
    assert_eq!(text(&run).matches("min distance").count(), 8);

    let sharded = folder("sharded");
    let shards: Vec<_> = ["0/2", "1/2"]
        .iter()
        .map(|shard| {
            Command::new(env!("CARGO_BIN_EXE_subdiff"))
                .args(with(&sharded, &["--shard", shard]))
                .env("SUBDIFF_RUNS", folder(&format!("runs-{}", &shard[..1])))
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for shard in shards {
        let output = shard.wait_with_output().unwrap();
        assert!(output.status.success(), "{}", text(&output));
        assert!(
            text(&output).contains("2 units of work"),
            "{}",
            text(&output)
        );
    }
    let report = with(&sharded, &["--report-only"]);
    let run = subdiff(
        &report.iter().map(String::as_str).collect::<Vec<_>>(),
        dir.path(),
    );
    assert!(run.status.success(), "{}", text(&run));
    let read = |root: &Path, relative: &str| std::fs::read(root.join(relative)).unwrap();
    for relative in [
        "table.md",
        "rope/authored/mppi/seed0.csv",
        "rope/authored/mppi/seed1.csv",
        "rope/authored/straight-line/seed0.csv",
        "rope/authored/straight-line/seed1.csv",
    ] {
        assert_eq!(
            read(&single, relative),
            read(&sharded, relative),
            "{relative}"
        );
    }
    let table = std::fs::read_to_string(single.join("table.md")).unwrap();
    assert!(
        table.contains("(2 × 2)") && !table.contains("stale"),
        "{table}"
    );
    // The table of fewer pairs shows theirs and calls the others' rows neither shown nor stale.
    let mut fewer = with(&single, &["--report-only"]);
    let only = fewer.iter().position(|a| a == "circle,hairpin").unwrap();
    fewer[only] = "circle".into();
    let run = subdiff(
        &fewer.iter().map(String::as_str).collect::<Vec<_>>(),
        dir.path(),
    );
    assert!(run.status.success(), "{}", text(&run));
    let table = std::fs::read_to_string(single.join("table.md")).unwrap();
    assert!(
        table.contains("(1 × 2)") && !table.contains("stale"),
        "{table}"
    );

    // A rerun finds every row current and runs nothing; a longer episode makes them stale.
    let run = subdiff_with_env(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        dir.path(),
        &[("SUBDIFF_RUNS", &folder("runs-single"))],
    );
    assert!(run.status.success(), "{}", text(&run));
    assert_eq!(
        text(&run).matches("min distance").count(),
        0,
        "{}",
        text(&run)
    );
    let mut longer = with(&single, &["--report-only"]);
    let steps = longer.iter().position(|a| a == "2").unwrap();
    longer[steps] = "3".into();
    let run = subdiff(
        &longer.iter().map(String::as_str).collect::<Vec<_>>(),
        dir.path(),
    );
    assert!(run.status.success(), "{}", text(&run));
    let table = std::fs::read_to_string(single.join("table.md")).unwrap();
    assert!(table.contains("8 rows are stale"), "{table}");

    // A damaged row file is one error that names it.
    std::fs::write(single.join("rope/authored/mppi/seed1.csv"), "pair,score\n").unwrap();
    let run = subdiff(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        dir.path(),
    );
    let message = text(&run);
    assert!(!run.status.success());
    assert!(
        message.contains("seed1.csv") && message.contains("not a row file"),
        "{message}"
    );
}
