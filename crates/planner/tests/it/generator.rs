//! The level loop with a reachability model and level samplers made for the test: d̂ is
//! proportional to the stacked distance (100 steps a metre), and the samplers interpolate.

use std::sync::Arc;

use crate::Proportional;

use subdiff_diffusion::{LevelQuery, even_positions, interpolation_matrix};
use subdiff_planner::{
    GeneratorConfig, LevelSampler, Resolution, Selection, StraightLine, SubgoalGenerator,
};

/// Level 1 puts its middle state a fifth of the way; every later level interpolates the
/// previous one, placed at its positions, at the new level's even positions (what f_φ's
/// latent interpolation does, in state space).
struct Warped;

impl LevelSampler for Warped {
    fn hierarchy(&self) -> &[usize] {
        &[2, 3, 5, 9]
    }

    fn sample_level(
        &self,
        query: &LevelQuery,
        samples: usize,
        _seed: u64,
    ) -> subdiff_planner::Result<Vec<Vec<Vec<f32>>>> {
        let chain: Vec<Vec<f32>> = if query.length == 3 {
            let fifth = query
                .o_cur
                .iter()
                .zip(query.o_goal)
                .map(|(a, b)| a + 0.2 * (b - a))
                .collect();
            vec![query.o_cur.to_vec(), fifth, query.o_goal.to_vec()]
        } else {
            let m_prev = query.previous.len();
            let r = interpolation_matrix(query.positions, &even_positions(query.length));
            (0..query.length)
                .map(|i| {
                    (0..query.o_cur.len())
                        .map(|c| {
                            (0..m_prev)
                                .map(|j| r[i * m_prev + j] * query.previous[j][c])
                                .sum()
                        })
                        .collect()
                })
                .collect()
        };
        Ok(vec![chain; samples])
    }
}

fn generator(sampler: Box<dyn LevelSampler>, config: GeneratorConfig) -> SubgoalGenerator {
    SubgoalGenerator::new(sampler, Arc::new(Proportional(100.0)), config, 10.0).unwrap()
}

#[test]
fn redistribution_puts_more_subgoals_in_the_long_segment() {
    let fixed = |redistribution| GeneratorConfig {
        redistribution,
        resolution: Resolution::Fixed(2),
        ..GeneratorConfig::default()
    };
    // From 0 to 1 m (d̂ 100): level 1 is [0, 0.2, 1], its long segment 0.2 → 1.
    let inside_long = |redistribution| {
        let g = generator(Box::new(Warped), fixed(redistribution))
            .generate(&[0.0], &[1.0], None, 0)
            .unwrap();
        assert_eq!((g.level, g.chain.len()), (2, 5));
        g.chain[1..4].iter().filter(|s| s[0] > 0.2 + 1e-6).count()
    };
    let (with, without) = (inside_long(true), inside_long(false));
    assert_eq!((with, without), (3, 1), "inner subgoals beyond 0.2 m");
}

#[test]
fn the_loop_stops_at_the_first_level_whose_largest_distance_is_below_h() {
    let g = generator(
        Box::new(StraightLine::new(vec![2, 3, 5, 9, 17])),
        GeneratorConfig::default(),
    );
    // 0.3 m: d̂ 30, then 15 (3 states), then 7.5 (5 states) < H = 10.
    let generated = g.generate(&[0.0, 0.0], &[0.3, 0.0], None, 0).unwrap();
    assert_eq!((generated.level, generated.chain.len()), (2, 5));
    assert!(generated.largest_distance() < 10.0);
    assert_eq!(generated.segments.len(), 4);
    // Far away: the finest level, even if some segment is still too long.
    let far = g.generate(&[0.0, 0.0], &[3.0, 0.0], None, 0).unwrap();
    assert_eq!((far.level, far.chain.len()), (4, 17));
    assert!(far.largest_distance() > 10.0);
    // A threshold of 5 steps instead of H: one level finer (3.75 < 5 at 9 states).
    let strict = generator(
        Box::new(StraightLine::new(vec![2, 3, 5, 9, 17])),
        GeneratorConfig {
            threshold: Some(5.0),
            ..GeneratorConfig::default()
        },
    );
    let finer = strict.generate(&[0.0, 0.0], &[0.3, 0.0], None, 0).unwrap();
    assert_eq!((finer.level, finer.chain.len()), (3, 9));
}

#[test]
fn a_goal_within_reach_is_the_whole_chain() {
    let g = generator(
        Box::new(StraightLine::new(vec![2, 3, 5])),
        GeneratorConfig::default(),
    );
    let near = g.generate(&[0.0], &[0.05], None, 0).unwrap();
    assert_eq!(near.level, 0);
    assert_eq!(near.chain, vec![vec![0.0], vec![0.05]]);
    // A fixed resolution refines anyway (the fixed-number-of-subgoals ablations).
    let fixed = generator(
        Box::new(StraightLine::new(vec![2, 3, 5])),
        GeneratorConfig {
            resolution: Resolution::Fixed(2),
            ..GeneratorConfig::default()
        },
    );
    assert_eq!(
        fixed
            .generate(&[0.0], &[0.05], None, 0)
            .unwrap()
            .chain
            .len(),
        5
    );
}

/// Three candidates a level: a detour, the straight line, a longer detour.
struct Candidates;

impl LevelSampler for Candidates {
    fn hierarchy(&self) -> &[usize] {
        &[2, 3]
    }

    fn sample_level(
        &self,
        query: &LevelQuery,
        _samples: usize,
        _seed: u64,
    ) -> subdiff_planner::Result<Vec<Vec<Vec<f32>>>> {
        let (a, b) = (query.o_cur.to_vec(), query.o_goal.to_vec());
        let mid = |y: f32| vec![0.5 * (a[0] + b[0]), y];
        Ok([0.3, 0.0, 0.6]
            .map(|y| vec![a.clone(), mid(y), b.clone()])
            .to_vec())
    }
}

#[test]
fn selection_keeps_the_chain_it_says() {
    let pick = |selection| {
        let config = GeneratorConfig {
            chains: 3,
            selection,
            ..GeneratorConfig::default()
        };
        generator(Box::new(Candidates), config)
            .generate(&[0.0, 0.0], &[1.0, 0.0], None, 0)
            .unwrap()
            .chain[1][1]
    };
    assert_eq!(pick(Selection::First), 0.3);
    assert_eq!(pick(Selection::ShortestSegment), 0.0);
    assert_eq!(pick(Selection::ShortestTotal), 0.0);
}

#[test]
fn bad_configs_are_refused() {
    let refused = |config: GeneratorConfig| {
        SubgoalGenerator::new(
            Box::new(StraightLine::new(vec![2, 3])),
            Arc::new(Proportional(100.0)),
            config,
            10.0,
        )
        .is_err()
    };
    assert!(refused(GeneratorConfig {
        chains: 0,
        ..GeneratorConfig::default()
    }));
    assert!(refused(GeneratorConfig {
        resolution: Resolution::Fixed(0),
        ..GeneratorConfig::default()
    }));
    for threshold in [0.0, -1.0, f64::NAN] {
        assert!(refused(GeneratorConfig {
            threshold: Some(threshold),
            ..GeneratorConfig::default()
        }));
    }
    assert!(
        SubgoalGenerator::new(
            Box::new(StraightLine::new(vec![2, 3])),
            Arc::new(Proportional(100.0)),
            GeneratorConfig::default(),
            f64::NAN
        )
        .is_err()
    );
}

#[test]
fn the_notebook_lever_configs_read_and_each_changes_one_setting() {
    use subdiff_planner::PlannerConfig;
    let dir = subdiff_tasks::assets_dir().join("configs");
    let base = PlannerConfig::read(&dir.join("planner.toml")).unwrap();
    let mut read = 0;
    for entry in std::fs::read_dir(dir.join("notebook-levers")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        // `train-*.toml` are training configs.
        if !name.ends_with(".toml") || name.starts_with("train-") {
            continue;
        }
        let lever = PlannerConfig::read(&path).unwrap();
        // One section differs from the base config, and nothing else.
        let sections = [
            lever.mppi != base.mppi,
            lever.reach != base.reach,
            lever.generator != base.generator,
            lever.stall_progress != base.stall_progress,
        ];
        assert_eq!(sections.iter().filter(|&&d| d).count(), 1, "{name}");
        assert_eq!(
            (&lever.goal_set, lever.regenerate_every),
            (&base.goal_set, base.regenerate_every),
            "{name}"
        );
        read += 1;
    }
    assert!(read >= 4, "{read} lever files");
}

#[test]
fn refining_a_longer_chain_starts_at_the_first_level_that_holds_it() {
    let fixed = GeneratorConfig {
        redistribution: false,
        resolution: Resolution::Fixed(3),
        ..GeneratorConfig::default()
    };
    let g = generator(Box::new(Warped), fixed);
    // [o_cur, o_G] is the level loop from level 0.
    let fresh = g.generate(&[0.0], &[1.0], None, 0).unwrap();
    let pair = g.refine(&[vec![0.0], vec![1.0]], None, 0, 0).unwrap();
    assert_eq!(fresh, pair);
    // Four states stand for level 1 (its next, 5 states, is the first to hold them): Warped's
    // level 1 (the fifth of the way) is skipped, and level 2 interpolates them.
    let coarse = [vec![0.0], vec![0.6], vec![0.8], vec![1.0]];
    let warm = g.refine(&coarse, None, 0, 0).unwrap();
    assert_eq!((warm.level, warm.chain.len()), (3, 9));
    let at_quarter = warm.chain[2][0];
    assert!((at_quarter - 0.45).abs() < 1e-6, "{at_quarter}");
    assert!(
        (fresh.chain[2][0] - 0.1).abs() < 1e-6,
        "{}",
        fresh.chain[2][0]
    );
    // A chain longer than the finest level is kept as it is; one state is refused.
    let longer: Vec<Vec<f32>> = (0..10).map(|i| vec![i as f32 / 9.0]).collect();
    let kept = g.refine(&longer, None, 0, 0).unwrap();
    assert_eq!((kept.level, &kept.chain), (3, &longer));
    assert!(g.refine(&[vec![0.0]], None, 0, 0).is_err());
}
