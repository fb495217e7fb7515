//! Kinematics of the 7-DOF Barrett WAM, with the cup at its tool frame.
//!
//! Standard Denavit–Hartenberg parameters as Barrett publishes them for the
//! 7-DOF WAM (`T_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`, metres):
//!
//! | joint | a | α | d |
//! |---|---|---|---|
//! | 1 | 0 | −π/2 | 0 |
//! | 2 | 0 | π/2 | 0 |
//! | 3 | 0.045 | −π/2 | 0.55 |
//! | 4 | −0.045 | π/2 | 0 |
//! | 5 | 0 | −π/2 | 0.3 |
//! | 6 | 0 | π/2 | 0 |
//! | 7 | 0 | 0 | 0.0609 |
//!
//! The cup frame is the tool frame: the string's anchor at its origin and the
//! cup's opening along its z axis. Inverse kinematics (for turning a
//! Cartesian demonstration into joint space) is damped least squares on the
//! cup's position and the direction of its axis, with the redundancy pulled
//! towards a rest posture in the null space.

use nalgebra::{DMatrix, DVector};

use super::physics::{cross, dot, mul_transposed, scale, sub, CupMotion, Mat3, Vec3};

const HALF_PI: f64 = core::f64::consts::FRAC_PI_2;

/// `(a, α, d)` per joint.
pub const DH: [(f64, f64, f64); 7] = [
    (0.0, -HALF_PI, 0.0),
    (0.0, HALF_PI, 0.0),
    (0.045, -HALF_PI, 0.55),
    (-0.045, HALF_PI, 0.0),
    (0.0, -HALF_PI, 0.3),
    (0.0, HALF_PI, 0.0),
    (0.0, 0.0, 0.0609),
];

/// Joint angles.
pub type Joints = [f64; 7];

/// A posture with the cup upright in front of the robot, used as the rest
/// posture of the inverse kinematics.
pub const REST: Joints = [0.0, 0.9, 0.0, 1.6, 0.0, -2.5, 0.0];

/// Position and orientation of the tool (cup) frame in the base frame.
pub fn forward(q: &Joints) -> (Vec3, Mat3) {
    chain(q, |_, _| {})
}

/// The origins of the base frame and of each joint's frame along the arm,
/// base first and the tool (cup) frame last: the link chain, for drawing
/// the arm. The last point is [`forward`]'s position, bit for bit.
pub fn link_chain(q: &Joints) -> [Vec3; 8] {
    let mut points = [[0.0; 3]; 8];
    let mut next = points.iter_mut().skip(1);
    chain(q, |p, _| {
        if let Some(slot) = next.next() {
            *slot = *p;
        }
    });
    points
}

/// `(sin α, cos α)` of each joint's twist in [`DH`], computed once: the
/// chain runs three times a control tick on the ideal plant (the cup's
/// motion by central differences), and these were half its trigonometry.
static TWISTS: std::sync::LazyLock<[(f64, f64); 7]> =
    std::sync::LazyLock::new(|| DH.map(|(_, alpha, _)| (libm::sin(alpha), libm::cos(alpha))));

/// The DH chain, calling `visit` with each frame's origin and orientation
/// in the base frame, joint 1's first; the tool frame's at the end.
fn chain(q: &Joints, mut visit: impl FnMut(&Vec3, &Mat3)) -> (Vec3, Mat3) {
    let mut r: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut p: Vec3 = [0.0; 3];
    for ((&(a, _, d), &(sa, ca)), &theta) in DH.iter().zip(TWISTS.iter()).zip(q) {
        // One argument reduction for both, with `sin`'s and `cos`'s bits
        // (libm's `sincos` runs their kernels on the same reduction; tested).
        let (st, ct) = libm::sincos(theta);
        let local: Mat3 = [
            [ct, -st * ca, st * sa],
            [st, ct * ca, -ct * sa],
            [0.0, sa, ca],
        ];
        let offset = [a * ct, a * st, d];
        for (i, pi) in p.iter_mut().enumerate() {
            *pi += r[i][0] * offset[0] + r[i][1] * offset[1] + r[i][2] * offset[2];
        }
        let mut next = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                next[i][j] = r[i][0] * local[0][j] + r[i][1] * local[1][j] + r[i][2] * local[2][j];
            }
        }
        r = next;
        visit(&p, &r);
    }
    (p, r)
}

fn along(q: &Joints, qd: &Joints, qdd: &Joints, t: f64) -> Joints {
    let mut out = *q;
    for j in 0..7 {
        out[j] += qd[j] * t + 0.5 * qdd[j] * t * t;
    }
    out
}

/// The cup's pose and motion when the joints move with `q, q̇, q̈`:
/// velocity, acceleration and angular velocity are central differences of
/// the forward kinematics along the joint trajectory (step 1 ms, error of
/// order 10⁻⁶ of the values).
pub fn cup_motion(q: &Joints, qd: &Joints, qdd: &Joints) -> CupMotion {
    let h = 1e-3;
    let (p0, r0) = forward(q);
    let (p1, r1) = forward(&along(q, qd, qdd, h));
    let (pm, rm) = forward(&along(q, qd, qdd, -h));
    let velocity = scale(sub(p1, pm), 0.5 / h);
    let acceleration = scale(
        [
            p1[0] - 2.0 * p0[0] + pm[0],
            p1[1] - 2.0 * p0[1] + pm[1],
            p1[2] - 2.0 * p0[2] + pm[2],
        ],
        1.0 / (h * h),
    );
    // Ṙ Rᵀ = [ω]×; its skew part gives ω.
    let mut w = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let rdot = |k: usize| (r1[i][k] - rm[i][k]) / (2.0 * h);
            w[i][j] = rdot(0) * r0[j][0] + rdot(1) * r0[j][1] + rdot(2) * r0[j][2];
        }
    }
    let angular_velocity = [
        0.5 * (w[2][1] - w[1][2]),
        0.5 * (w[0][2] - w[2][0]),
        0.5 * (w[1][0] - w[0][1]),
    ];
    CupMotion {
        position: p0,
        velocity,
        acceleration,
        rotation: r0,
        angular_velocity,
    }
}

/// The cup's axis (tool z) in the base frame.
pub fn axis(r: &Mat3) -> Vec3 {
    [r[0][2], r[1][2], r[2][2]]
}

/// Why inverse kinematics failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("inverse kinematics did not converge: position error {position_error:.2e} m, axis error {axis_error:.2e}")]
pub struct IkError {
    /// Remaining position error, m.
    pub position_error: f64,
    /// Remaining axis error (sine of the angle).
    pub axis_error: f64,
}

/// Two unit vectors orthogonal to `up` (unit).
fn orthogonal_pair(up: Vec3) -> (Vec3, Vec3) {
    let helper = if up[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u1 = cross(up, helper);
    let n1 = dot(u1, u1).sqrt();
    let u1 = scale(u1, 1.0 / n1);
    (u1, cross(up, u1))
}

/// Position error and the axis's components orthogonal to `up`: five
/// independent residuals for five constraints.
fn residual(q: &Joints, target: Vec3, up: Vec3) -> [f64; 5] {
    let (p, r) = forward(q);
    let e = sub(p, target);
    let (u1, u2) = orthogonal_pair(up);
    let a = axis(&r);
    [e[0], e[1], e[2], dot(a, u1), dot(a, u2)]
}

/// Joint angles that put the cup at `target` with its axis along `up`,
/// starting from `seed`.
pub fn inverse(target: Vec3, up: Vec3, seed: &Joints) -> Result<Joints, IkError> {
    let mut q = *seed;
    let h = 1e-6;
    for _ in 0..200 {
        let r0 = residual(&q, target, up);
        let pos_err = (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]).sqrt();
        let axis_err = (r0[3] * r0[3] + r0[4] * r0[4]).sqrt();
        let aligned = dot(axis(&forward(&q).1), up) > 0.0;
        if pos_err < 1e-11 && axis_err < 1e-11 && aligned {
            return Ok(q);
        }
        let mut jac = DMatrix::<f64>::zeros(5, 7);
        for j in 0..7 {
            let (mut plus, mut minus) = (q, q);
            plus[j] += h;
            minus[j] -= h;
            let (rp, rm) = (residual(&plus, target, up), residual(&minus, target, up));
            for i in 0..5 {
                jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let lambda = 1e-4;
        let jjt = &jac * jac.transpose() + DMatrix::<f64>::identity(5, 5) * (lambda * lambda);
        let Some(inv) = jjt.try_inverse() else { break };
        let pinv = jac.transpose() * inv;
        let err = DVector::from_row_slice(&r0);
        let mut step = -(&pinv * err);
        // Pull towards the rest posture while far from the target; near it,
        // pure Gauss-Newton steps converge without the projection's leakage.
        if pos_err + axis_err > 1e-6 {
            let null = DMatrix::<f64>::identity(7, 7) - &pinv * &jac;
            let toward_rest = DVector::from_fn(7, |j, _| 0.05 * (REST[j] - q[j]));
            step += null * toward_rest;
        }
        let norm = step.norm();
        if norm > 0.2 {
            step *= 0.2 / norm;
        }
        for j in 0..7 {
            q[j] += step[j];
        }
    }
    let r0 = residual(&q, target, up);
    Err(IkError {
        position_error: (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]).sqrt(),
        axis_error: (r0[3] * r0[3] + r0[4] * r0[4]).sqrt(),
    })
}

/// How the joints should accelerate to accelerate the cup along each world
/// axis while keeping its axis where it is: the first three columns of the
/// damped pseudo-inverse of the Jacobian of (cup position, tilt of the cup
/// axis) at `q`, so `q̈ = M a` for a cup acceleration `a` (the velocity
/// product term `J̇ q̇` left out). `M[joint][axis]`.
pub fn cartesian_to_joint(q: &Joints) -> [[f64; 3]; 7] {
    let up = axis(&forward(q).1);
    let h = 1e-6;
    let mut jac = DMatrix::<f64>::zeros(5, 7);
    for j in 0..7 {
        let (mut plus, mut minus) = (*q, *q);
        plus[j] += h;
        minus[j] -= h;
        let (rp, rm) = (
            residual(&plus, [0.0; 3], up),
            residual(&minus, [0.0; 3], up),
        );
        for i in 0..5 {
            jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
        }
    }
    let lambda = 1e-3;
    let jjt = &jac * jac.transpose() + DMatrix::<f64>::identity(5, 5) * (lambda * lambda);
    let mut out = [[0.0; 3]; 7];
    if let Some(inv) = jjt.try_inverse() {
        let pinv = jac.transpose() * inv;
        for (j, row) in out.iter_mut().enumerate() {
            for (e, v) in row.iter_mut().enumerate() {
                *v = pinv[(j, e)];
            }
        }
    }
    out
}

/// A world vector in the cup frame (for tests and plots).
pub fn to_cup_frame(r: &Mat3, v: Vec3) -> Vec3 {
    mul_transposed(r, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sincos_has_the_bits_of_sin_and_cos() {
        let same = |x: f64| {
            let (s, c) = libm::sincos(x);
            let (s0, c0) = (libm::sin(x), libm::cos(x));
            assert!(
                s.to_bits() == s0.to_bits() || (s.is_nan() && s0.is_nan()),
                "sin {x:e}"
            );
            assert!(
                c.to_bits() == c0.to_bits() || (c.is_nan() && c0.is_nan()),
                "cos {x:e}"
            );
        };
        // Joint angles well past any joint's range, densely.
        let n = 400_000;
        for i in -n..=n {
            same(f64::from(i) * (4.0 * core::f64::consts::PI / f64::from(n)));
        }
        // Every branch of the reduction: tiny (the two small-angle cut-offs
        // differ), near the octants' edges, large, and not finite.
        let mut x: f64 = 1e-300;
        while x < 1e300 {
            for v in [x, -x, x * (1.0 + 1e-15), x.next_up(), x.next_down()] {
                same(v);
            }
            x *= 1.37;
        }
        for k in -64..=64 {
            let edge = f64::from(k) * core::f64::consts::FRAC_PI_4;
            for v in [edge, edge.next_up(), edge.next_down()] {
                same(v);
            }
        }
        for v in [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MAX,
        ] {
            same(v);
        }
    }

    #[test]
    fn the_twists_are_libms_sines_and_cosines_of_the_dh_alphas() {
        for (&(_, alpha, _), &(s, c)) in DH.iter().zip(TWISTS.iter()) {
            assert_eq!(s.to_bits(), libm::sin(alpha).to_bits());
            assert_eq!(c.to_bits(), libm::cos(alpha).to_bits());
        }
    }

    #[test]
    fn cartesian_to_joint_moves_the_cup_along_the_asked_axis_without_tilting_it() {
        let q = REST;
        let m = cartesian_to_joint(&q);
        let (p0, r0) = forward(&q);
        for e in 0..3 {
            // A small joint step along column e moves the cup along axis e.
            let eps = 1e-5;
            let mut moved = q;
            for (j, row) in m.iter().enumerate() {
                moved[j] += eps * row[e];
            }
            let (p1, r1) = forward(&moved);
            let d = sub(p1, p0);
            for (k, dk) in d.iter().enumerate() {
                let want = if k == e { eps } else { 0.0 };
                assert!((dk - want).abs() < 1e-3 * eps, "axis {e}: {d:?}");
            }
            let tilt = sub(axis(&r1), axis(&r0));
            assert!(
                dot(tilt, tilt).sqrt() < 1e-3 * eps,
                "axis {e} tilts the cup"
            );
        }
    }

    #[test]
    fn the_link_chain_runs_from_the_base_to_the_cup() {
        let points = link_chain(&REST);
        assert_eq!(points[0], [0.0; 3], "the base");
        assert_eq!(points[7], forward(&REST).0, "the cup, bit for bit");
        // Upper arm 0.55 m (with the 0.045 m offsets), forearm 0.3 m, hand 0.0609 m.
        let length = |a: Vec3, b: Vec3| dot(sub(b, a), sub(b, a)).sqrt();
        let upper = length(points[2], points[3]);
        assert!((upper - (0.55f64 * 0.55 + 0.045 * 0.045).sqrt()).abs() < 1e-12);
        assert!((length(points[4], points[5]) - 0.3).abs() < 1e-12);
        assert!((length(points[6], points[7]) - 0.0609).abs() < 1e-12);
    }

    #[test]
    fn the_kinematics_are_the_rigid_body_models() {
        // One arm: the cup frame here is the tool frame of the dynamics
        // (libbarrett's table, d₇ = 0.0609 m, and its tool plate), so the
        // ideal and the realistic plant put the cup at the same place.
        use crate::tasks::ball_in_cup::dynamics::{Arm, JointVector};
        let arm = Arm::wam();
        let mut x = 0x1234_5678_u32;
        for _ in 0..50 {
            let q: Joints = core::array::from_fn(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                (f64::from(x) / f64::from(u32::MAX) - 0.5) * 6.0
            });
            let (p, r) = forward(&q);
            let m = arm.tool_motion(
                &JointVector::from(q),
                &JointVector::zeros(),
                &JointVector::zeros(),
            );
            for i in 0..3 {
                assert!(
                    (p[i] - m.position[i]).abs() < 1e-12,
                    "{p:?} vs {}",
                    m.position
                );
                for (j, rij) in r[i].iter().enumerate() {
                    assert!((rij - m.rotation[(i, j)]).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn zero_posture_points_straight_up() {
        let (p, r) = forward(&[0.0; 7]);
        // Arm stretched up: shoulder-elbow 0.55, elbow-wrist 0.3, wrist-tool 0.0609.
        assert!(
            (p[2] - 0.9109).abs() < 1e-12 && p[0].abs() < 1e-12 && p[1].abs() < 1e-12,
            "{p:?}"
        );
        assert!((axis(&r)[2] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rest_posture_holds_the_cup_upright_in_front() {
        let (p, r) = forward(&REST);
        assert!(p[0] > 0.3, "in front: {p:?}");
        assert!(axis(&r)[2] > 0.999, "upright: {:?}", axis(&r));
    }

    #[test]
    fn inverse_kinematics_reaches_upright_targets() {
        let (start, _) = forward(&REST);
        let mut seed = REST;
        for k in 0..20 {
            let target = [
                start[0] - 0.006 * k as f64,
                start[1] - 0.005 * k as f64,
                start[2] + 0.008 * k as f64,
            ];
            let q = inverse(target, [0.0, 0.0, 1.0], &seed).unwrap();
            let (p, r) = forward(&q);
            assert!(sub(p, target).iter().all(|e| e.abs() < 1e-9));
            assert!((axis(&r)[2] - 1.0).abs() < 1e-9);
            seed = q;
        }
    }

    #[test]
    fn cup_motion_differences_match_a_known_rotation() {
        // Turning only the first joint spins the cup about the base's z axis.
        let q = REST;
        let mut qd = [0.0; 7];
        qd[0] = 0.7;
        let m = cup_motion(&q, &qd, &[0.0; 7]);
        assert!(
            (m.angular_velocity[2] - 0.7).abs() < 1e-6,
            "{:?}",
            m.angular_velocity
        );
        let expected = cross([0.0, 0.0, 0.7], m.position);
        assert!(sub(m.velocity, expected).iter().all(|e| e.abs() < 1e-6));
    }
}
