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
//!
//! For recordings whose noise is not known, [`choose_half_width`] picks the
//! window per channel by leave-one-out cross-validation (the PRESS statistic
//! of the local fit): each interior sample is predicted by the quadratic
//! through its `2w` neighbours without it, and the `w` with the smallest mean
//! squared prediction error wins. Noise makes a wider window predict better
//! (it averages the noise), curvature a narrower one (less bias), so the
//! choice balances the two the way the data asks; on a smooth recording it
//! stays at the narrowest window. A smoothing spline would need its own
//! smoothing parameter chosen the same way; the local fit keeps one filter
//! for both cases.

/// Default half-width of the window, in samples.
pub const DEFAULT_HALF_WIDTH: usize = 2;

/// The widest window [`choose_half_width`] tries, in samples each side.
pub const MAX_HALF_WIDTH: usize = 25;

/// How the derivative filter's window is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Window {
    /// This half-width, in samples.
    Fixed(usize),
    /// Per channel, by leave-one-out cross-validation ([`choose_half_width`]).
    Auto,
}

impl core::str::FromStr for Window {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(Window::Auto);
        }
        match s.parse::<usize>() {
            Ok(w) if (1..=MAX_HALF_WIDTH).contains(&w) => Ok(Window::Fixed(w)),
            _ => Err(format!(
                "`{s}` is neither `auto` nor a half-width between 1 and {MAX_HALF_WIDTH} samples"
            )),
        }
    }
}

/// The half-width in `2..=MAX_HALF_WIDTH` whose local quadratic fit best
/// predicts each left-out interior sample of `position`; the default for a
/// channel too short to tell.
pub fn choose_half_width(time: &[f64], position: &[f64]) -> usize {
    let n = time.len().min(position.len());
    // The same samples are predicted for every candidate, so the scores compare.
    let widest = MAX_HALF_WIDTH.min(n.saturating_sub(1) / 4);
    if widest < 2 {
        return DEFAULT_HALF_WIDTH;
    }
    let inner = widest..n - widest;
    let mut best = (f64::INFINITY, DEFAULT_HALF_WIDTH);
    let mut t = Vec::with_capacity(2 * widest);
    let mut q = Vec::with_capacity(2 * widest);
    for w in 2..=widest {
        let mut press = 0.0;
        for i in inner.clone() {
            t.clear();
            q.clear();
            for j in (i - w..=i + w).filter(|&j| j != i) {
                t.push(time[j]);
                q.push(position[j]);
            }
            let e = quadratic_value(&t, &q, time[i]) - position[i];
            press += e * e;
        }
        if press < best.0 {
            best = (press, w);
        }
    }
    best.1
}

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
    let [_, b, c] = quadratic(t, q, t0);
    (b, c)
}

/// The least-squares quadratic through `(t, q)` evaluated at `t0`.
fn quadratic_value(t: &[f64], q: &[f64], t0: f64) -> f64 {
    quadratic(t, q, t0)[0]
}

/// Least-squares `[a, b, c]` of `q ≈ a + b x + c x²` with `x = t − t0`
/// (all 0 for a singular window).
fn quadratic(t: &[f64], q: &[f64], t0: f64) -> [f64; 3] {
    // Normal equations, with x scaled by the window's span for conditioning.
    let span = match (t.first(), t.last()) {
        (Some(first), Some(last)) => (last - first).max(f64::MIN_POSITIVE),
        _ => return [0.0; 3],
    };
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
        Some([a, b, c]) => [a, b / span, c / (span * span)],
        None => [0.0; 3],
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

    /// A deterministic stand-in for sensor noise: uniform in ±`amplitude`.
    fn noise(i: usize, amplitude: f64) -> f64 {
        let x = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
        amplitude * (2.0 * (x as f64 / (1u64 << 53) as f64) - 1.0)
    }

    #[test]
    fn cross_validation_keeps_a_smooth_recording_narrow_and_widens_for_noise() {
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 / 500.0).collect();
        let smooth: Vec<f64> = t.iter().map(|t| (3.0 * t).sin()).collect();
        assert_eq!(choose_half_width(&t, &smooth), 2);
        let noisy: Vec<f64> = smooth
            .iter()
            .enumerate()
            .map(|(i, q)| q + noise(i, 1e-3))
            .collect();
        let w = choose_half_width(&t, &noisy);
        assert!(w >= 8, "{w}");
        // The wider window's velocity is the better one on the noisy recording.
        let truth: Vec<f64> = t.iter().map(|t| 3.0 * (3.0 * t).cos()).collect();
        let err = |w| {
            let (v, _) = estimate(&t, &noisy, w);
            let inner = 30..t.len() - 30;
            inner.map(|i| (v[i] - truth[i]).powi(2)).sum::<f64>()
        };
        assert!(err(w) < 0.2 * err(2), "{} vs {}", err(w), err(2));
    }

    #[test]
    fn window_parses_or_says_what_is_allowed() {
        assert_eq!("auto".parse::<Window>(), Ok(Window::Auto));
        assert_eq!("7".parse::<Window>(), Ok(Window::Fixed(7)));
        for bad in ["0", "26", "-1", "wide", "nan"] {
            assert!(
                bad.parse::<Window>().unwrap_err().contains("half-width"),
                "{bad}"
            );
        }
        // Too short a channel to tell keeps the default.
        assert_eq!(
            choose_half_width(&[0.0, 1.0, 2.0], &[0.0, 1.0, 4.0]),
            DEFAULT_HALF_WIDTH
        );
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
