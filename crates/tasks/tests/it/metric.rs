//! The metric and scripted motions.

use subdiff_tasks::Script;
use subdiff_tasks::metric::{distance_cm, mean_std};

#[test]
fn the_metric_is_the_stacked_norm_in_centimetres() {
    let goal = vec![0.0; 30];
    let mut state = vec![0.0; 30];
    state[0] = 0.03;
    state[29] = 0.04;
    assert!((distance_cm(&state, &goal) - 5.0).abs() < 1e-12);
    let (mean, std) = mean_std(&[2.0, 4.0]);
    assert_eq!((mean, std), (3.0, 1.0));
}

#[test]
fn script_controls_reach_each_waypoint_within_the_step_bound() {
    let script = Script {
        waypoints: vec![[0.1, 0.0, 0.0], [0.1, 0.05, 0.0]],
        settle: 3,
    };
    let controls = script.controls([0.0; 3], 0.02, 11).unwrap();
    assert_eq!(controls.len(), 5 + 3 + 3);
    assert!(
        controls
            .iter()
            .all(|u| u.iter().map(|x| x * x).sum::<f64>().sqrt() <= 0.02 + 1e-15)
    );
    let end = controls
        .iter()
        .fold([0.0; 3], |p, u| [p[0] + u[0], p[1] + u[1], p[2] + u[2]]);
    assert!((end[0] - 0.1).abs() < 1e-12 && (end[1] - 0.05).abs() < 1e-12);
    assert_eq!(controls[controls.len() - 1], [0.0; 3]);
}
