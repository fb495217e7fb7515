//! The hand-designed ball-in-a-cup swing, standing in for the thesis's
//! kinesthetic teach-in and motion capture.
//!
//! The cup (3-D, y stays 0) follows three smooth strokes, all in metres and
//! seconds relative to its start, with `mj` the minimum-jerk profile
//! `10s³ − 15s⁴ + 6s⁵` and `sin⁴` a smooth bump:
//!
//! 1. back-swing: `x −= 0.10 sin⁴(π t / 0.6)` for `t < 0.6` — sets the ball
//!    swinging slightly ahead of the cup;
//! 2. yank: `z += 0.60 mj((t − 0.40) / 0.25)` — pulls the ball up; the cup
//!    then stops harder than gravity, the string goes slack and the ball flies on;
//! 3. catch: `x += 0.10 mj((t − 0.55) / 0.30)` — moves the cup around the
//!    rising ball and under it as it falls.
//!
//! The stroke sizes and times were set by hand, watching the simulated ball.
//! Played back exactly, the swing catches the ball a few millimetres off the
//! cup's center; imitated with 31 kernels per primitive, it misses (see the tests
//! in `tests/`), as the thesis's reproduction "misses the cup by several
//! centimeters". The demonstration files record the cup's position and the
//! ball's position relative to the cup (`ext_ball_*`), as motion capture
//! would; the joint-space file is the same cup path through the WAM's inverse
//! kinematics, starting at [`JOINT_WORKSPACE_START`] with the cup upright.

use super::physics::{add, sub, Ball, CupMotion, TOY};
use super::wam;
use crate::demo::{Channel, Demonstration};
use crate::synthetic::{minimum_jerk_profile as mj, sample_times};

/// Duration of the demonstration, s.
pub const CARTESIAN_DURATION: f64 = 1.6;

/// Where the joint-space demonstration starts the cup, in the WAM's base frame.
pub const JOINT_WORKSPACE_START: [f64; 3] = [0.45, 0.0, -0.1];

fn bump4(t: f64, end: f64) -> f64 {
    if t <= 0.0 || t >= end {
        0.0
    } else {
        let s = libm::sin(core::f64::consts::PI * t / end);
        s * s * s * s
    }
}

/// The three strokes of the swing (see the module docs), metres and seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Strokes {
    /// Back-swing size and duration.
    pub back: (f64, f64),
    /// Yank height, start and duration.
    pub yank: (f64, f64, f64),
    /// Catch distance, start and duration.
    pub catch: (f64, f64, f64),
}

/// The bundled swing.
pub const SWING: Strokes = Strokes {
    back: (0.10, 0.6),
    yank: (0.60, 0.40, 0.25),
    catch: (0.10, 0.55, 0.30),
};

/// The cup's position at `t`, relative to its start, for `strokes`.
pub fn cup_position_of(strokes: &Strokes, t: f64) -> [f64; 3] {
    let (b, bt) = strokes.back;
    let (y, y0, yt) = strokes.yank;
    let (c, c0, ct) = strokes.catch;
    let x = -b * bump4(t, bt) + c * mj((t - c0) / ct);
    let z = y * mj((t - y0) / yt);
    [x, 0.0, z]
}

/// The cup's position at `t`, relative to its start.
pub fn cup_position(t: f64) -> [f64; 3] {
    cup_position_of(&SWING, t)
}

/// The cup's motion at `t` by central differences of [`cup_position`].
pub fn cup_motion(t: f64) -> CupMotion {
    cup_motion_of(&SWING, t)
}

/// The cup's motion at `t` for `strokes`.
pub fn cup_motion_of(strokes: &Strokes, t: f64) -> CupMotion {
    let h = 1e-4;
    let (p, plus, minus) = (
        cup_position_of(strokes, t),
        cup_position_of(strokes, t + h),
        cup_position_of(strokes, t - h),
    );
    let mut v = [0.0; 3];
    let mut a = [0.0; 3];
    for i in 0..3 {
        v[i] = (plus[i] - minus[i]) / (2.0 * h);
        a[i] = (plus[i] - 2.0 * p[i] + minus[i]) / (h * h);
    }
    CupMotion::upright(p, v, a)
}

/// Plays the swing back exactly (the cup on the analytic path) and returns
/// the ball relative to the cup at every sample time, and where the ball
/// crossed the rim plane downwards.
pub fn playback(times: &[f64]) -> (Vec<[f64; 3]>, Option<[f64; 2]>) {
    playback_of(&SWING, times)
}

/// [`playback`] of `strokes`.
pub fn playback_of(strokes: &Strokes, times: &[f64]) -> (Vec<[f64; 3]>, Option<[f64; 2]>) {
    let dt = crate::rollout::DT;
    let start = cup_motion_of(strokes, 0.0);
    let mut ball = Ball {
        position: add(start.position, [0.0, 0.0, -TOY.string_length]),
        velocity: [0.0; 3],
    };
    let mut relative = Vec::with_capacity(times.len());
    let mut crossing = None;
    for (i, &t) in times.iter().enumerate() {
        let cup = cup_motion_of(strokes, t);
        relative.push(sub(ball.position, cup.position));
        let mut ahead = cup;
        ahead.position = add(
            ahead.position,
            [
                dt * cup.velocity[0],
                dt * cup.velocity[1],
                dt * cup.velocity[2],
            ],
        );
        let step = times.get(i + 1).map_or(dt, |next| next - t);
        let events = ball.step(&ahead, &TOY, step);
        crossing = crossing.or(events.crossed_rim_downwards);
    }
    (relative, crossing)
}

/// The Cartesian demonstration at 500 Hz: `cup_x`, `cup_y`, `cup_z` and the
/// ball relative to the cup, `ext_ball_x`, `ext_ball_y`, `ext_ball_z`.
pub fn cartesian() -> Demonstration {
    cartesian_of(&SWING)
}

/// The Cartesian demonstration of `strokes`.
pub fn cartesian_of(strokes: &Strokes) -> Demonstration {
    let time = sample_times(CARTESIAN_DURATION, 500.0);
    let cup: Vec<[f64; 3]> = time.iter().map(|&t| cup_position_of(strokes, t)).collect();
    let (ball, _) = playback_of(strokes, &time);
    let column = |name: &str, values: &[[f64; 3]], i: usize| {
        Channel::new(name, values.iter().map(|v| v[i]).collect())
    };
    Demonstration {
        dofs: vec![
            column("cup_x", &cup, 0),
            column("cup_y", &cup, 1),
            column("cup_z", &cup, 2),
        ],
        ext: vec![
            column("ext_ball_x", &ball, 0),
            column("ext_ball_y", &ball, 1),
            column("ext_ball_z", &ball, 2),
        ],
        time,
    }
}

/// The joint-space demonstration at 500 Hz: `j1` … `j7` putting the cup on
/// the Cartesian path (offset to [`JOINT_WORKSPACE_START`]) with its axis
/// vertical, each sample's inverse kinematics started from the previous
/// sample's solution (the first from [`wam::REST`]), plus the same
/// `ext_ball_*` columns.
pub fn joint() -> Result<Demonstration, wam::IkError> {
    let cartesian = cartesian();
    let mut seed = wam::REST;
    let mut joints: Vec<Vec<f64>> = (0..7)
        .map(|_| Vec::with_capacity(cartesian.len()))
        .collect();
    for &t in &cartesian.time {
        let target = add(JOINT_WORKSPACE_START, cup_position(t));
        let q = wam::inverse(target, [0.0, 0.0, 1.0], &seed)?;
        for (column, &value) in joints.iter_mut().zip(&q) {
            column.push(value);
        }
        seed = q;
    }
    Ok(Demonstration {
        dofs: joints
            .into_iter()
            .enumerate()
            .map(|(j, values)| Channel::new(format!("j{}", j + 1), values))
            .collect(),
        ext: cartesian.ext,
        time: cartesian.time,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn played_back_exactly_the_swing_catches_the_ball() {
        let times = sample_times(CARTESIAN_DURATION, 500.0);
        let (relative, crossing) = playback(&times);
        let [x, y] = crossing.expect("the ball comes down through the rim plane");
        let miss = libm::hypot(x, y);
        assert!(miss < 0.01, "miss {miss}");
        let end = relative.last().unwrap();
        assert!(
            libm::hypot(end[0], end[1]) < TOY.cup_radius && end[2] > 0.0 && end[2] < TOY.cup_height
        );
    }

    #[test]
    fn the_joint_demonstration_puts_the_cup_on_the_cartesian_path() {
        let demo = joint().unwrap();
        for i in (0..demo.len()).step_by(50) {
            let q: [f64; 7] = core::array::from_fn(|j| demo.dofs[j].position[i]);
            let (p, r) = wam::forward(&q);
            let expected = add(JOINT_WORKSPACE_START, cup_position(demo.time[i]));
            assert!(sub(p, expected).iter().all(|e| e.abs() < 1e-9));
            assert!(wam::axis(&r)[2] > 1.0 - 1e-9);
        }
        // Smooth: no joint jumps more than 0.05 rad between 2 ms samples.
        for j in 0..7 {
            let worst = demo.dofs[j]
                .position
                .windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(0.0, f64::max);
            assert!(worst < 0.05, "joint {j} jumps {worst}");
        }
    }
}
