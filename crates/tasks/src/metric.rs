//! The evaluation metric of the paper's Table 1.
//!
//! The distance between an object state and the goal is the Euclidean norm of the stacked
//! difference of all keypoint coordinates (K × 3 = 30 values for both tasks), reported in
//! centimetres. An episode's score is the minimum of that distance over its steps.

/// The norm of the stacked keypoint difference, in cm (inputs in metres, K × 3 values each).
pub fn distance_cm(keypoints: &[f64], goal: &[f64]) -> f64 {
    assert_eq!(
        keypoints.len(),
        goal.len(),
        "object states of different sizes"
    );
    100.0
        * keypoints
            .iter()
            .zip(goal)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
}

/// The mean and the (population) standard deviation of `values`.
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}
