//! Velocities and accelerations estimated from sampled positions.
//!
//! The filter is a local quadratic least-squares fit (Savitzky–Golay,
//! generalised to non-uniform sample times): around each sample `i` it fits
//! `q(t) ≈ a + b (t − tᵢ) + c (t − tᵢ)²` to the `2w + 1` nearest samples and
//! takes `q̇ᵢ = b`, `q̈ᵢ = 2c`. Near the ends the window slides inwards so it
//! always holds `2w + 1` samples. With `w = 1` it is the exact parabola through
//! three points (central differences on a uniform grid); the default `w = 2`
//! (five samples, 8 ms at 500 Hz) damps sensor noise while leaving a smooth
//! movement's derivatives unbiased up to its third derivative.

/// Default half-width of the window, in samples.
pub const DEFAULT_HALF_WIDTH: usize = 2;

/// Velocity and acceleration at every sample of `position` taken at `time`.
///
/// `time` must be strictly increasing and as long as `position`, with at least
/// three samples (the demonstration parser guarantees five).
pub fn estimate(time: &[f64], position: &[f64], half_width: usize) -> (Vec<f64>, Vec<f64>) {
    let n = time.len().min(position.len());
    let w = half_width.max(1).min(n.saturating_sub(1) / 2).max(1);
    let mut velocity = Vec::with_capacity(n);
    let mut acceleration = Vec::with_capacity(n);
    for i in 0..n {
        let lo = i.saturating_sub(w).min(n.saturating_sub(2 * w + 1));
        let hi = (lo + 2 * w + 1).min(n);
        let (b, c) = quadratic_fit(&time[lo..hi], &position[lo..hi], time[i]);
        velocity.push(b);
        acceleration.push(2.0 * c);
    }
    (velocity, acceleration)
}

/// Least-squares `(b, c)` of `q ≈ a + b x + c x²` with `x = t − t0`.
fn quadratic_fit(t: &[f64], q: &[f64], t0: f64) -> (f64, f64) {
    // Normal equations, with x scaled by the window's span for conditioning.
    let span = (t[t.len() - 1] - t[0]).max(f64::MIN_POSITIVE);
    let mut s = [0.0f64; 5];
    let mut r = [0.0f64; 3];
    for (&ti, &qi) in t.iter().zip(q) {
        let x = (ti - t0) / span;
        let mut p = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += p;
            if k < 3 {
                r[k] += p * qi;
            }
            p *= x;
        }
    }
    let m = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
    match solve3(m, r) {
        Some([_, b, c]) => (b / span, c / (span * span)),
        None => (0.0, 0.0),
    }
}

/// Solves a 3×3 system by Cramer's rule; `None` if it is singular.
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if d.abs() < 1e-300 || !d.is_finite() {
        return None;
    }
    let mut out = [0.0; 3];
    for (col, o) in out.iter_mut().enumerate() {
        let mut mc = m;
        for row in 0..3 {
            mc[row][col] = r[row];
        }
        *o = det(&mc) / d;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_a_parabola_on_a_non_uniform_grid() {
        let t: Vec<f64> = (0..40)
            .map(|i| 0.01 * i as f64 + 0.002 * ((i * 7) % 3) as f64)
            .collect();
        let q: Vec<f64> = t.iter().map(|t| 1.0 - 2.0 * t + 3.0 * t * t).collect();
        let (v, a) = estimate(&t, &q, 2);
        for i in 0..t.len() {
            assert!((v[i] - (-2.0 + 6.0 * t[i])).abs() < 1e-8, "v at {i}");
            assert!((a[i] - 6.0).abs() < 1e-6, "a at {i}");
        }
    }

    #[test]
    fn close_for_a_smooth_movement_at_500_hz() {
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 / 500.0).collect();
        let q: Vec<f64> = t.iter().map(|t| (3.0 * t).sin()).collect();
        let (v, a) = estimate(&t, &q, DEFAULT_HALF_WIDTH);
        for i in 0..t.len() {
            // The one-sided windows at the ends carry a third-derivative bias.
            let end = i < 2 || i + 2 >= t.len();
            let (tol_v, tol_a) = if end { (1e-3, 0.2) } else { (1e-4, 1e-3) };
            assert!((v[i] - 3.0 * (3.0 * t[i]).cos()).abs() < tol_v, "v at {i}");
            assert!((a[i] + 9.0 * (3.0 * t[i]).sin()).abs() < tol_a, "a at {i}");
        }
    }
}
