//! The subgoal chain: reached subgoals leave, the final goal stays.

use subdiff_mppi::{ReachRule, SubgoalChain};

fn chain() -> SubgoalChain {
    let goals = (0..4)
        .map(|i| vec![i as f64 * 0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
        .collect();
    SubgoalChain::new(goals, ReachRule::default()).unwrap()
}

#[test]
fn reaching_a_subgoal_removes_it_and_those_before_it() {
    let mut chain = chain();
    assert_eq!(chain.update(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0]), 0);
    // Within 3 cm (stacked) of subgoal 0 only.
    assert_eq!(chain.update(&[0.01, 0.01, 0.0, 0.0, 0.01, 0.0]), 1);
    assert_eq!(chain.remaining().len(), 3);
    assert_eq!(chain.remaining()[0][0], 0.1); // renumbered: old subgoal 1 is now 0
    // Reaching old subgoal 2 skips old subgoal 1 as well.
    assert_eq!(chain.update(&[0.21, 0.0, 0.0, 0.0, 0.0, 0.0]), 2);
    assert_eq!(chain.remaining().len(), 1);
}

#[test]
fn the_final_goal_is_never_removed() {
    let mut chain = chain();
    // At the final goal, far from the others: they all go, the goal stays.
    assert_eq!(chain.update(&[0.3, 0.0, 0.0, 0.0, 0.0, 0.0]), 3);
    assert_eq!(chain.update(&[0.3, 0.0, 0.0, 0.0, 0.0, 0.0]), 0);
    assert_eq!(chain.update(&[0.0; 6]), 0);
    assert_eq!(chain.remaining(), [chain.final_goal().to_vec()]);
    assert_eq!(chain.final_goal()[0], 3.0 * 0.1);
}

#[test]
fn invalid_chains_are_refused() {
    assert!(SubgoalChain::new(vec![], ReachRule::within(0.03)).is_err());
    assert!(SubgoalChain::new(vec![vec![0.0; 3], vec![0.0; 6]], ReachRule::within(0.03)).is_err());
    assert!(SubgoalChain::new(vec![vec![f64::NAN; 3]], ReachRule::within(0.03)).is_err());
    assert!(SubgoalChain::new(vec![vec![0.0; 3]], ReachRule::within(-1.0)).is_err());
}

#[test]
fn skip_beaten_drops_the_subgoals_a_later_one_beats() {
    let goals: Vec<Vec<f64>> = (0..4).map(|i| vec![i as f64 * 0.1, 0.0]).collect();
    let rule = ReachRule {
        threshold: 0.01,
        skip_beaten: true,
    };
    let mut chain = SubgoalChain::new(goals.clone(), rule).unwrap();
    // Nearest subgoal 0: nothing is beaten.
    assert_eq!(chain.update(&[0.02, 0.05]), 0);
    // Past subgoal 1 towards 2, reaching neither: 0 and 1 are beaten by 2.
    assert_eq!(chain.update(&[0.17, 0.05]), 2);
    assert_eq!(chain.remaining()[0][0], 0.2);
    // Without the switch the same state reaches nothing.
    let mut plain = SubgoalChain::new(goals, ReachRule::within(0.01)).unwrap();
    assert_eq!(plain.update(&[0.17, 0.05]), 0);
    // Nearest the final goal: only it stays.
    assert_eq!(chain.update(&[0.5, 0.0]), 1);
    assert_eq!(chain.remaining().len(), 1);
}
