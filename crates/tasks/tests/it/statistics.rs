//! The 50-pair statistics sets (and the notebook's validation set, by the same rules): the
//! stored files are their rules' output, at the authored pairs' start-to-goal distances,
//! reached within the limit, and apart from every other set.

use subdiff_tasks::metric::distance_cm;
use subdiff_tasks::{NotebookTask, RopeTask, Task, TestPair, TestSet};

/// The start-to-goal distance of a pair (cm), from its start as the episode has it.
fn distance(task: &dyn Task, pair: &TestPair) -> f64 {
    let episode = task.episode(pair).unwrap();
    assert!(
        episode.goal_path.len() <= task.episode_limit() + 1,
        "{}",
        pair.name
    );
    distance_cm(&episode.goal_path[0], &pair.goal)
}

#[test]
fn the_statistics_sets_are_their_rules_output_at_the_authored_distances() {
    let tasks: [Box<dyn Task>; 2] = [
        Box::new(RopeTask::new().unwrap()),
        Box::new(NotebookTask::new().unwrap()),
    ];
    for task in &tasks {
        let task = task.as_ref();
        let stored = TestSet::read(task.statistics_set_path(), task).unwrap();
        let generated = task.generate_statistics_pairs().unwrap();
        assert_eq!((stored.pairs.len(), generated.len()), (50, 50));
        let authored = TestSet::read(task.test_set_path(), task).unwrap();
        let distances: Vec<f64> = authored.pairs.iter().map(|p| distance(task, p)).collect();
        let (low, high) = distances
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &d| (l.min(d), h.max(d)));
        // Every other set's seeds.
        let mut others: Vec<u64> = authored.pairs.iter().map(|p| p.seed).collect();
        let mut extra = vec![task.validation_set_path()];
        extra.extend([false, true].map(|v| task.obstacle_set_path(v)));
        for path in extra.iter().filter(|p| p.exists()) {
            others.extend(
                TestSet::read(path, task)
                    .unwrap()
                    .pairs
                    .iter()
                    .map(|p| p.seed),
            );
        }
        for (g, s) in generated.iter().zip(&stored.pairs) {
            assert_eq!(
                (&g.name, g.seed, &g.start, &g.goal_script),
                (&s.name, s.seed, &s.start, &s.goal_script)
            );
            assert!(distance_cm(&g.goal, &s.goal) < 1.0, "{}", g.name);
            assert!(!others.contains(&s.seed), "{}: seed {}", s.name, s.seed);
            let d = distance(task, s);
            assert!(
                low.floor() - 1.0 <= d && d <= high.ceil() + 1.0,
                "{} of {}: {d:.1} cm outside the authored {low:.1} to {high:.1}",
                s.name,
                task.name()
            );
        }
        // Every name once: sorted first, so that any two equal names meet and one is dropped.
        let mut names: Vec<&str> = stored.pairs.iter().map(|p| p.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), 50, "{}: a pair name is repeated", task.name());
    }
}

#[test]
fn the_notebook_validation_set_is_the_fifty_pairs_rules_with_seeds_of_its_own() {
    let task = NotebookTask::new().unwrap();
    let stored = TestSet::read(task.validation_set_path(), &task).unwrap();
    let generated = task.generate_validation_pairs().unwrap();
    assert_eq!((stored.pairs.len(), generated.len()), (10, 10));
    let fifty = TestSet::read(task.statistics_set_path(), &task).unwrap();
    let authored = TestSet::read(task.test_set_path(), &task).unwrap();
    for (i, (g, s)) in generated.iter().zip(&stored.pairs).enumerate() {
        assert_eq!(
            (&g.name, g.seed, &g.start, &g.goal_script),
            (&s.name, s.seed, &s.start, &s.goal_script)
        );
        assert_eq!(s.name, format!("validation-{i}"));
        assert!(distance_cm(&g.goal, &s.goal) < 1.0, "{}", g.name);
        assert!((8600..8600 + 10 * 10).contains(&s.seed), "{}", s.name);
        for other in fifty.pairs.iter().chain(&authored.pairs) {
            assert_ne!(other.seed, s.seed, "{} and {}", s.name, other.name);
        }
        let d = distance(&task, s);
        assert!((205.0..=252.0).contains(&d), "{}: {d:.1} cm", s.name);
    }
}
