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

/// How unlike the object a state is: the mean absolute change, metres, of the distances
/// between the keypoint pairs `pairs` from those of `reference` (the object as modelled). For
/// the rope, the error of its link lengths; for the notebook, how far its covers bend. Both
/// states hold K × 3 values.
pub fn shape_error(state: &[f64], reference: &[f64], pairs: &[(usize, usize)]) -> f64 {
    let distance = |s: &[f64], (i, j): (usize, usize)| {
        (0..3)
            .map(|c| (s[3 * i + c] - s[3 * j + c]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let total: f64 = pairs
        .iter()
        .map(|&p| (distance(state, p) - distance(reference, p)).abs())
        .sum();
    total / pairs.len().max(1) as f64
}
