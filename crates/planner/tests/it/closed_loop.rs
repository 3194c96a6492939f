//! The MPC loop on the rope in MuJoCo, briefly and with a small MPPI: chains regenerate on
//! schedule and end at the goal; the factory builds the same MPPI alone; the oracle follows
//! the goal script's states.

use std::sync::Arc;

use candle_core::Device;

use crate::Proportional;

use subdiff_mppi::{GoalSetConfig, MppiConfig, ReachRule, stacked_distance};
use subdiff_nn::Trainer;
use subdiff_planner::{
    ChainTracker, GeneratorConfig, GeneratorSource, Method, Models, MppiPlanner, PlannerConfig,
    StraightLine, SubgoalGenerator, SubgoalPlanner, SubgoalSource,
};
use subdiff_tasks::{Episode, EpisodeRecord, RopeTask, Task, TestSet, run_episode};

fn small_mppi() -> MppiConfig {
    MppiConfig {
        num_samples: 24,
        horizon: 6,
        ..MppiConfig::default()
    }
}

fn episode(task: &RopeTask, seed: u64) -> Episode {
    let set = TestSet::read(task.test_set_path(), task).unwrap();
    let mut episode = task.episode(&set.pairs[4]).unwrap();
    episode.seed = seed;
    episode
}

/// The straight line over levels (2, 3, 5, 9), d̂ = `steps_a_metre` × distance, H = 6.
fn straight_line_generator(steps_a_metre: f64) -> SubgoalGenerator {
    SubgoalGenerator::new(
        Box::new(StraightLine::new(vec![2, 3, 5, 9])),
        Arc::new(Proportional(steps_a_metre)),
        GeneratorConfig::default(),
        6.0,
    )
    .unwrap()
}

fn straight_line_planner(task: &RopeTask) -> SubgoalPlanner {
    let generator = straight_line_generator(40.0);
    let tracker = ChainTracker::new(
        task.model(),
        small_mppi(),
        GoalSetConfig::default(),
        ReachRule::default(),
        2,
    )
    .unwrap();
    SubgoalPlanner::new(
        "straight-line",
        Box::new(GeneratorSource::new(generator, 0.0)),
        tracker,
        10,
    )
}

fn regenerations(record: &EpisodeRecord) -> Vec<usize> {
    record
        .steps
        .iter()
        .enumerate()
        .filter_map(|(t, s)| s.generation.as_ref().map(|_| t))
        .collect()
}

#[test]
fn straight_line_chains_regenerate_every_ten_steps_and_end_at_the_goal() {
    let task = RopeTask::new().unwrap();
    let episode = episode(&task, 5);
    let run = || {
        let mut planner = straight_line_planner(&task);
        run_episode(&task, &mut planner, &episode, Some(25)).unwrap()
    };
    let record = run();
    assert_eq!(regenerations(&record), [0, 10, 20]);
    for step in &record.steps {
        assert!(step.subgoals >= 1);
        if let Some(g) = &step.generation {
            assert_eq!(g.chain.last().unwrap(), &episode.goal);
            // The adaptive loop refines until 40 d̂ a metre is below H = 6, or level 3.
            assert!(g.level >= 1 && g.level <= 3, "level {}", g.level);
            assert_eq!(g.chain.len(), [2, 3, 5, 9][g.level] - 1);
            assert!(step.subgoals <= g.chain.len());
        }
    }
    // Subgoals leave the chain only as they are reached, between regenerations.
    for w in record.steps.windows(2) {
        if w[1].generation.is_none() {
            assert!(w[1].subgoals <= w[0].subgoals);
        }
    }
    assert!(record.distances_cm[25] < record.distances_cm[0]);
    assert_eq!(record.distances_cm, run().distances_cm);
}

#[test]
fn the_oracle_follows_the_goal_scripts_states() {
    let task = RopeTask::new().unwrap();
    let episode = episode(&task, 1);
    let config = PlannerConfig {
        mppi: small_mppi(),
        oracle_subgoals: 6,
        ..PlannerConfig::default()
    };
    let mut planner = Method::Oracle
        .planner(task.model(), &config, &Models::default(), 2)
        .unwrap();
    assert_eq!(planner.name(), "oracle");
    let record = run_episode(&task, planner.as_mut(), &episode, Some(12)).unwrap();
    assert_eq!(regenerations(&record), [0, 10]);
    let first = record.steps[0].generation.as_ref().unwrap();
    assert_eq!(first.chain.len(), 6);
    assert_eq!(first.chain.last().unwrap(), &episode.goal);
    // Every subgoal but the goal is a state of the goal path, in its order.
    let index = |s: &Vec<f64>| {
        episode
            .goal_path
            .iter()
            .position(|p| stacked_distance(p, s) == 0.0)
            .unwrap()
    };
    let indices: Vec<usize> = first.chain[..5].iter().map(index).collect();
    assert!(indices.windows(2).all(|w| w[0] < w[1]), "{indices:?}");
    assert!(indices[0] > 0);
    // Without a goal path, the oracle says so.
    let mut blind = Method::Oracle
        .planner(task.model(), &config, &Models::default(), 2)
        .unwrap();
    let no_path = Episode {
        goal_path: Vec::new(),
        ..episode
    };
    let err = run_episode(&task, blind.as_mut(), &no_path, Some(2)).unwrap_err();
    assert!(err.to_string().contains("goal path"), "{err}");
}

#[test]
fn the_factory_builds_mppi_alone_as_the_planner_itself() {
    let task = RopeTask::new().unwrap();
    let episode = episode(&task, 3);
    let config = PlannerConfig {
        mppi: small_mppi(),
        ..PlannerConfig::default()
    };
    let mut built = Method::Mppi
        .planner(task.model(), &config, &Models::default(), 2)
        .unwrap();
    let mut direct =
        MppiPlanner::new(task.model(), small_mppi(), GoalSetConfig::default(), 1).unwrap();
    let a = run_episode(&task, built.as_mut(), &episode, Some(6)).unwrap();
    let b = run_episode(&task, &mut direct, &episode, Some(6)).unwrap();
    assert_eq!(a.distances_cm, b.distances_cm);
    assert!(
        a.steps
            .iter()
            .all(|s| s.subgoals == 1 && s.generation.is_none())
    );
}

#[test]
fn methods_parse_by_name_and_say_what_they_miss() {
    for method in Method::ALL {
        assert_eq!(method.name().parse::<Method>().unwrap(), method);
    }
    let err = "diffuser".parse::<Method>().unwrap_err();
    assert!(err.to_string().contains("subgoal-diffuser"), "{err}");
    let task = RopeTask::new().unwrap();
    for method in [Method::SubgoalDiffuser, Method::StraightLine] {
        let err = method
            .planner(
                task.model(),
                &PlannerConfig::default(),
                &Models::default(),
                1,
            )
            .err()
            .unwrap();
        assert!(err.to_string().contains("needs a trained"), "{err}");
    }
    let bad = PlannerConfig {
        regenerate_every: 0,
        ..PlannerConfig::default()
    };
    assert!(
        Method::Mppi
            .planner(task.model(), &bad, &Models::default(), 1)
            .is_err()
    );
}

#[test]
fn a_regeneration_without_progress_goes_one_level_finer_for_the_rest_of_the_episode() {
    let task = RopeTask::new().unwrap();
    let episode = episode(&task, 5);
    let levels = |stall_progress: f64| {
        // One d̂ step a metre: the goal always looks within reach of H = 6.
        let mut source = GeneratorSource::new(straight_line_generator(1.0), stall_progress);
        source.reset(&episode).unwrap();
        let away = |by: f64| episode.goal.iter().map(|g| g + by).collect::<Vec<_>>();
        // Still, still, 55 cm nearer, still three times, then 55 cm further.
        let mut levels: Vec<usize> = [0.2, 0.2, 0.1, 0.1, 0.1, 0.1, 0.2]
            .into_iter()
            .map(|by| source.generate(&away(by), 0).unwrap().level)
            .collect();
        // A new episode starts from the adaptive loop again.
        source.reset(&episode).unwrap();
        levels.push(source.generate(&away(0.1), 0).unwrap().level);
        levels
    };
    assert_eq!(levels(0.0), [0; 8]);
    assert_eq!(levels(0.01), [0, 1, 1, 2, 3, 3, 3, 0]);
}

/// A small diffuser with a local scene encoder for the rope (untrained: its chains still
/// depend on its scene feature), trained two steps on rope trajectories in a scene of the
/// table alone.
fn scene_diffuser(task: &RopeTask) -> Arc<subdiff_diffusion::SubgoalDiffuser> {
    use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};
    use subdiff_diffusion::{
        CloudSpec, DiffuserConfig, DiffusionTrainer, LocalScene, SceneConfig, TrainConfig,
        UnetConfig,
    };
    let start = episode(task, 0).goal_path;
    let d = start[0].len();
    let meta = DatasetMeta {
        task: "rope".into(),
        timestep: 0.02,
        substeps: 1,
        seed: 0,
        keypoint_names: (0..d / 3).map(|i| format!("k{i}")).collect(),
        model: None,
        policy: None,
    };
    let steps = 16;
    let mut dataset = Dataset::new(meta, steps, 1).unwrap();
    for id in 0..2u64 {
        dataset
            .push(&Trajectory {
                id,
                keypoints: start[..=steps].iter().flatten().copied().collect(),
                gripper: vec![0.0; (steps + 1) * 3],
                actions: vec![0.0; steps * 3],
                obstacles: episode(task, 0).scene.shapes().to_vec(),
            })
            .unwrap();
    }
    let scene = SceneConfig {
        global: None,
        local: Some(LocalScene::over(CloudSpec::chain(d / 3, 3))),
    };
    let config = TrainConfig {
        model: DiffuserConfig {
            unet: UnetConfig {
                state_dim: d,
                global_dim: 2 * d + scene.feature(),
                dim: 8,
                dim_mults: vec![1, 2],
                groups: 4,
                ..UnetConfig::default()
            },
            scene,
            hierarchy: vec![2, 3, 5],
            ..DiffuserConfig::default()
        },
        batch_size: 2,
        ..TrainConfig::default()
    };
    let mut trainer = DiffusionTrainer::new(&config, &dataset, vec![0, 1], &Device::Cpu).unwrap();
    trainer.step().unwrap();
    Arc::new(trainer.ema_model().unwrap())
}

#[test]
fn a_scene_conditioned_diffuser_sees_the_episodes_scene() {
    use subdiff_diffusion::{Sampler, SceneContext};
    use subdiff_planner::DiffuserSampler;
    let task = RopeTask::new().unwrap();
    let model = scene_diffuser(&task);
    // d̂ of 100 steps a metre against H = 6: the loop goes to the finest level.
    let generator = || {
        SubgoalGenerator::new(
            Box::new(DiffuserSampler::new(model.clone(), Sampler::Ddim(4))),
            Arc::new(Proportional(100.0)),
            GeneratorConfig::default(),
            6.0,
        )
        .unwrap()
    };
    let mut source = GeneratorSource::new(generator(), 0.0);
    let table = episode(&task, 0);
    let mut raised = table.clone();
    // The same episode with the table 5 cm higher: another scene.
    let shapes = table.scene.shapes().iter().map(|s| match s {
        subdiff_sdf::Shape::Plane { normal, offset } => subdiff_sdf::Shape::Plane {
            normal: *normal,
            offset: offset + 0.05,
        },
        other => other.clone(),
    });
    raised.scene = subdiff_sdf::Scene::new(shapes.collect()).unwrap();
    assert_ne!(raised.scene, table.scene);
    let observed = &table.goal_path[0];
    let chain = |source: &mut GeneratorSource, episode: &Episode| {
        source.reset(episode).unwrap();
        source.generate(observed, 3).unwrap().chain
    };
    let (on_table, on_raised) = (chain(&mut source, &table), chain(&mut source, &raised));
    assert_ne!(on_table, on_raised);
    // What the generator makes with the scene given by hand, after its own reset.
    let context: Option<SceneContext> = generator().scene_context(&table.scene).unwrap();
    assert!(context.is_some());
    let to_f32 = |s: &[f64]| s.iter().map(|&v| v as f32).collect::<Vec<_>>();
    let direct = generator()
        .generate(&to_f32(observed), &to_f32(&table.goal), context.as_ref(), 3)
        .unwrap();
    let direct: Vec<Vec<f64>> = direct.chain[1..direct.chain.len() - 1]
        .iter()
        .map(|s| s.iter().map(|&v| f64::from(v)).collect())
        .collect();
    assert_eq!(direct, on_table[..on_table.len() - 1]);
}

/// The straight line over levels (2, 3, 5), recording the previous level of every query.
#[derive(Clone, Default)]
struct Recording(Arc<std::sync::Mutex<Vec<Vec<Vec<f32>>>>>);

impl subdiff_planner::LevelSampler for Recording {
    fn hierarchy(&self) -> &[usize] {
        &[2, 3, 5]
    }

    fn sample_level(
        &self,
        query: &subdiff_diffusion::LevelQuery,
        samples: usize,
        seed: u64,
    ) -> subdiff_planner::Result<Vec<Vec<Vec<f32>>>> {
        self.0.lock().unwrap().push(query.previous.to_vec());
        StraightLine::new(vec![2, 3, 5]).sample_level(query, samples, seed)
    }
}

#[test]
fn a_warm_start_refines_what_is_left_of_the_previous_chain() {
    use subdiff_planner::Resolution;
    let task = RopeTask::new().unwrap();
    let episode = episode(&task, 5);
    // The previous levels the second regeneration was given.
    let second = |warm_start: bool| {
        let recording = Recording::default();
        let config = GeneratorConfig {
            resolution: Resolution::Fixed(2),
            redistribution: false,
            warm_start,
            ..GeneratorConfig::default()
        };
        let generator = SubgoalGenerator::new(
            Box::new(recording.clone()),
            Arc::new(Proportional(100.0)),
            config,
            6.0,
        )
        .unwrap();
        let mut source = GeneratorSource::new(generator, 0.0);
        source.reset(&episode).unwrap();
        let start = &episode.goal_path[0];
        let first = source.generate(start, 0).unwrap().chain;
        assert_eq!(first.len(), 4, "level 2: three subgoals and the goal");
        recording.0.lock().unwrap().clear();
        // Observed at the first chain's first subgoal.
        let reached = first[0].clone();
        let chain = source.generate(&reached, 1).unwrap().chain;
        assert_eq!(chain.len(), 4);
        let previous = recording.0.lock().unwrap().clone();
        let f32s = |s: &[f64]| s.iter().map(|&v| v as f32).collect::<Vec<_>>();
        (
            previous,
            f32s(&reached),
            first.iter().map(|s| f32s(s)).collect::<Vec<_>>(),
        )
    };
    let (cold, reached, _) = second(false);
    let goal: Vec<f32> = episode.goal.iter().map(|&v| v as f32).collect();
    // Afresh: level 1 from [o_cur, o_G], then level 2.
    assert_eq!(cold.len(), 2);
    assert_eq!(cold[0], [reached.clone(), goal.clone()]);
    // Warm: the two subgoals left after the one reached, as the level before level 2 (the
    // first that holds four states): one query.
    let (warm, reached, first) = second(true);
    assert_eq!(
        warm,
        [vec![reached, first[1].clone(), first[2].clone(), goal]]
    );
}
