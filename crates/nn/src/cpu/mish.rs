//! Mish, x · tanh(softplus(x)), one pass each way and one exponential per element. With
//! n = eˣ (eˣ + 2), tanh(softplus(x)) = n / (n + 2), which is 1 in f32 beyond x = 20 (taken as
//! such, so nothing overflows), and the derivative t + x · sigmoid(x) · (1 − t²) is finite for
//! every finite input.

/// Beyond this, tanh(softplus(x)) is 1 in f32.
const SATURATED: f32 = 20.0;

/// (tanh(softplus(x)), sigmoid(x)).
fn tanh_softplus(x: f32) -> (f32, f32) {
    if x > SATURATED {
        return (1.0, 1.0);
    }
    let e = x.exp();
    let n = e * (e + 2.0);
    (n / (n + 2.0), e / (1.0 + e))
}

/// `y = mish(x)`.
pub fn mish_forward(x: &[f32], y: &mut [f32]) {
    assert_eq!(x.len(), y.len(), "mish: sizes differ");
    for (y, &x) in y.iter_mut().zip(x) {
        *y = x * tanh_softplus(x).0;
    }
}

/// `dx += dy · mish′(x)`.
pub fn mish_backward(x: &[f32], dy: &[f32], dx: &mut [f32]) {
    assert!(
        x.len() == dy.len() && x.len() == dx.len(),
        "mish: sizes differ"
    );
    for ((dx, &x), &dy) in dx.iter_mut().zip(x).zip(dy) {
        let (t, sigmoid) = tanh_softplus(x);
        *dx += dy * (t + x * sigmoid * (1.0 - t * t));
    }
}
