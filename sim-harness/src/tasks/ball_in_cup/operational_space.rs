//! The operational-space controller of the Cartesian ball-in-a-cup task
//! (§4.5): the core's desired cup position, velocity and acceleration become
//! WAM joint torques, with the cup held upright and the arm's redundancy
//! pulled towards a rest posture.
//!
//! It is the acceleration-based law with a dynamically consistent null
//! space of Nakanishi et al. (2007, "Operational space control: a
//! theoretical and empirical comparison"): the task is the cup's position
//! (3 rows of the tool Jacobian) and its tilt (the x and y rows of the
//! angular velocity, which move the cup's axis away from vertical; the yaw
//! about the axis is left free). With the task acceleration
//!
//! `ẍ* = ẍ_d + K_d (ẋ_d − ẋ) + K_p (x_d − x)` (position),
//! `ω̇* = K_p,r (a × ẑ) − K_d,r ω` (tilt, `a` the cup's axis),
//!
//! the joint accelerations are `q̈ = J̄ (ẍ* − J̇ q̇) + (I − J̄ J) q̈₀`, with
//! `J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁻¹` the inertia-weighted pseudo-inverse and
//! `q̈₀ = K_p,0 (q_rest − q) − K_d,0 q̇` the posture term, and the torque is
//! the model's `τ = M q̈ + h(q, q̇)`. The model does not know the ball, so
//! the string's pull is a disturbance the feedback has to reject, as on the
//! robot.

#[cfg(test)]
use nalgebra::SMatrix;
use nalgebra::Vector3;

use super::dynamics::{Arm, Articulated, JointVector, Motion, Posture, TipLoad, DOFS};
use super::lanes::Lane;
use super::spatial::{cross, V3};

/// Rows of the task: cup position and tilt.
const TASK: usize = 5;

/// Gains of the law, in accelerations (1/s², 1/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperationalGains {
    /// Cup position stiffness.
    pub kp: f64,
    /// Cup position damping.
    pub kd: f64,
    /// Tilt stiffness.
    pub kp_tilt: f64,
    /// Tilt damping.
    pub kd_tilt: f64,
    /// Posture stiffness in the null space.
    pub kp_posture: f64,
    /// Posture damping in the null space.
    pub kd_posture: f64,
}

/// Critically damped gains: 20 rad/s for the cup (a 0.3 s rise, well
/// inside the swing's 1.6 s and far below the 250 rad/s Nyquist of the
/// 500 Hz loop), 30 rad/s for the tilt, 5 rad/s for the posture.
pub const GAINS: OperationalGains = OperationalGains {
    kp: 400.0,
    kd: 40.0,
    kp_tilt: 900.0,
    kd_tilt: 60.0,
    kp_posture: 25.0,
    kd_posture: 10.0,
};

/// The cup's desired position, velocity and acceleration (base frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CupTarget {
    /// Position, m.
    pub position: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Acceleration, m/s².
    pub acceleration: Vector3<f64>,
}

/// Why no torque could be computed: the state or target is not finite, or
/// the arm is at a singularity of the task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("operational-space control has no solution here (non-finite state or a task singularity)")]
pub struct Singular;

/// The law, with its gains and the posture its null space pulls towards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperationalSpace {
    /// Gains.
    pub gains: OperationalGains,
    /// Rest posture of the redundancy, rad.
    pub rest: JointVector,
}

impl OperationalSpace {
    /// The joint torques for `target` at `q, q̇`.
    pub fn torque(
        &self,
        arm: &Arm,
        q: &JointVector,
        qd: &JointVector,
        target: &CupTarget,
    ) -> Result<JointVector, Singular> {
        let posture = arm.posture(q);
        let articulated = arm.articulated(&posture).ok_or(Singular)?;
        let motion = arm.motion(&posture, qd);
        self.torque_in(arm, &posture, &articulated, &motion, q, qd, target)
    }

    /// [`OperationalSpace::torque`] with the arm's `posture`, its
    /// articulated-body inertias and its `motion` at `q, q̇` already
    /// computed (the physics step at the same state uses them too).
    #[allow(clippy::too_many_arguments)]
    pub fn torque_in(
        &self,
        arm: &Arm,
        posture: &Posture,
        articulated: &Articulated,
        motion: &Motion,
        q: &JointVector,
        qd: &JointVector,
        target: &CupTarget,
    ) -> Result<JointVector, Singular> {
        let state = LawState {
            posture,
            articulated,
            motion,
            q: &(*q).into(),
            qd: &(*qd).into(),
        };
        let (tau, solved) = torque_of(&self.gains, &self.rest.into(), arm, &state, &[*target]);
        if solved & 1 == 1 {
            Ok(JointVector::from(tau))
        } else {
            Err(Singular)
        }
    }
}

/// The arm's state the law reads, in the scalar of the recursions.
pub(crate) struct LawState<'a, S> {
    pub(crate) posture: &'a Posture<S>,
    pub(crate) articulated: &'a Articulated<S>,
    pub(crate) motion: &'a Motion<S>,
    pub(crate) q: &'a [S; DOFS],
    pub(crate) qd: &'a [S; DOFS],
}

/// The law with `gains` and the rest posture `rest` in every lane of `S`
/// (one rollout's `f64`, or two rollouts side by side), lane `l` towards
/// `targets[l]`: the torques, and which lanes had a solution (bit `l`).
/// Each lane's bits are those of the law alone; where the law branches (the
/// Cholesky factor's pivots, the finite check) it does so lane by lane.
///
/// With `J̄ = M⁻¹ Jᵀ Λ`, `J̄ (ẍ* − J̇ q̇) + (I − J̄ J) q̈₀
/// = q̈₀ + M⁻¹ Jᵀ Λ (ẍ* − J̇ q̇ − J q̈₀)`: one solve with `Λ⁻¹`'s factor, no
/// inverse and no null-space matrix. The tool's motion at `q̈ = q̈₀` gives
/// `J̇ q̇ + J q̈₀`, and the model's torque for `q̈₀`, `τ₀ = M q̈₀ + h`, comes
/// from the same Newton–Euler pass; the task's part is then
/// `τ = τ₀ + Jᵀ z` (`= M (q̈₀ + M⁻¹ Jᵀ z) + h`).
pub(crate) fn torque_of<S: Lane>(
    gains: &OperationalGains,
    rest: &[S; DOFS],
    arm: &Arm<S>,
    state: &LawState<'_, S>,
    targets: &[CupTarget],
) -> ([S; DOFS], u32) {
    let g = gains;
    let k = S::splat;
    let (q, qd) = (state.q, state.qd);
    let posture_acc: [S; DOFS] =
        core::array::from_fn(|j| (rest[j] - q[j]) * k(g.kp_posture) - qd[j] * k(g.kd_posture));
    let (tau_posture, now) =
        arm.unloaded_inverse_dynamics_with_tool(state.posture, state.motion, &posture_acc, 1.0);
    // The cup's axis is the tool rotation's third column.
    let tilt = cross(now.rotation[2], [S::ZERO, S::ZERO, S::ONE]);
    let target = |f: fn(&CupTarget) -> Vector3<f64>| -> V3<S> {
        core::array::from_fn(|c| S::from_fn(|l| targets.get(l).map_or(0.0, |t| f(t)[c])))
    };
    let (tp, tv, ta) = (
        target(|t| t.position),
        target(|t| t.velocity),
        target(|t| t.acceleration),
    );
    let position: V3<S> = core::array::from_fn(|c| {
        ta[c] + (tv[c] - now.velocity[c]) * k(g.kd) + (tp[c] - now.position[c]) * k(g.kp)
            - now.acceleration[c]
    });
    let turn: V3<S> = core::array::from_fn(|c| {
        tilt[c] * k(g.kp_tilt)
            - now.angular_velocity[c] * k(g.kd_tilt)
            - now.angular_acceleration[c]
    });
    let desired = [position[0], position[1], position[2], turn[0], turn[1]];
    // Row r of J pairs with a unit wrench along row r (a force at the
    // tool along a base axis, or a moment about the base's x or y axis).
    // The articulated-body algorithm's inward pass gives each one's
    // innovations ε_r (O(n), no mass matrix), and with them
    // Λ⁻¹ = J M⁻¹ Jᵀ entry by entry, Σ_i ε_r,i ε_s,i / D_i (symmetric
    // positive definite away from singularities).
    let wrenches: [_; TASK] = core::array::from_fn(|r| arm.unit_wrench(state.posture, r));
    let innovations = arm.innovations_of(state.posture, state.articulated, &wrenches);
    let mut lambda_inv = [[S::ZERO; TASK]; TASK];
    for r in 0..TASK {
        for s in 0..=r {
            let v = Arm::innovation_product_of(state.articulated, &innovations[r], &innovations[s]);
            lambda_inv[r][s] = v;
            lambda_inv[s][r] = v;
        }
    }
    let (z, mut solved) = cholesky_solve(lambda_inv, desired);
    let task: [TipLoad; 2] = core::array::from_fn(|l| TipLoad {
        force: Vector3::new(z[0].lane(l), z[1].lane(l), z[2].lane(l)),
        moment: Vector3::new(z[3].lane(l), z[4].lane(l), 0.0),
    });
    let wrench = arm.tip_wrenches(state.posture, &task);
    let jt = arm.jacobian_transpose_of(state.posture, &wrench);
    let tau: [S; DOFS] = core::array::from_fn(|j| tau_posture[j] + jt[j]);
    for l in 0..S::LANES {
        if !tau.iter().all(|t| t.lane(l).is_finite()) {
            solved &= !(1 << l);
        }
    }
    (tau, solved)
}

/// `x` with `m x = b` for the symmetric positive definite `m` (its lower
/// triangle read) by its Cholesky factor, in `nalgebra`'s order of
/// operations (`Matrix::cholesky`, `Cholesky::solve`), so each lane has
/// the bits `nalgebra` gives; and which lanes' factor exists (bit `l`: no
/// pivot is zero, negative or not a number).
// Indices as `nalgebra`'s loops have them, so the order is visibly theirs.
#[allow(clippy::needless_range_loop)]
fn cholesky_solve<S: Lane, const N: usize>(mut m: [[S; N]; N], mut b: [S; N]) -> ([S; N], u32) {
    let mut solved = (1u32 << S::LANES) - 1;
    for j in 0..N {
        for k in 0..j {
            // `axpy`: column j below the diagonal += −L_jk · column k.
            let factor = -m[j][k];
            for i in j..N {
                m[i][j] = factor * m[i][k] + m[i][j];
            }
        }
        let diag = m[j][j];
        for l in 0..S::LANES {
            let d = diag.lane(l);
            // `try_sqrt` of a non-zero pivot, none for a negative or NaN
            // one: a factor only where the pivot is positive.
            if d.partial_cmp(&0.0) != Some(core::cmp::Ordering::Greater) {
                solved &= !(1 << l);
            }
        }
        let denom = diag.sqrt();
        m[j][j] = denom;
        for row in m.iter_mut().skip(j + 1) {
            row[j] = row[j] / denom;
        }
    }
    // L y = b, by columns.
    for i in 0..N {
        let coeff = b[i] / m[i][i];
        b[i] = coeff;
        for r in i + 1..N {
            b[r] = -coeff * m[r][i] + b[r];
        }
    }
    // Lᵀ x = y, each row's dot product summed from +0 in order.
    for i in (0..N).rev() {
        let dot = (i + 1..N).fold(S::ZERO, |sum, r| sum + m[r][i] * b[r]);
        b[i] = (b[i] - dot) / m[i][i];
    }
    (b, solved)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::ball_in_cup::lanes::F64x2;

    /// Random symmetric 5 × 5 matrices, most positive definite, some not.
    fn matrices() -> Vec<[[f64; TASK]; TASK]> {
        let mut x = 0x9e37_79b9_u32;
        let mut draw = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            f64::from(x) / f64::from(u32::MAX) - 0.5
        };
        (0..400)
            .map(|k| {
                let a: [[f64; TASK]; TASK] =
                    core::array::from_fn(|_| core::array::from_fn(|_| draw()));
                // A Aᵀ plus a diagonal that is sometimes too negative.
                let shift = if k % 7 == 0 { -2.0 } else { 1e-3 };
                core::array::from_fn(|i| {
                    core::array::from_fn(|j| {
                        let dot: f64 = (0..TASK).map(|m| a[i][m] * a[j][m]).sum();
                        dot + if i == j { shift } else { 0.0 }
                    })
                })
            })
            .collect()
    }

    #[test]
    fn the_factor_and_solve_have_nalgebras_bits_in_every_lane() {
        let ms = matrices();
        let mut refused = 0;
        for (k, m) in ms.iter().enumerate() {
            let b = [1.0, -2.0, 0.5, 3.0, -0.25].map(|v| v * (k as f64 + 1.0));
            let nalgebra = SMatrix::<f64, TASK, TASK>::from_fn(|i, j| m[i][j])
                .cholesky()
                .map(|c| c.solve(&SMatrix::<f64, TASK, 1>::from_column_slice(&b)));
            let (x, solved) = cholesky_solve(*m, b);
            match nalgebra {
                Some(n) => {
                    assert_eq!(solved, 1, "{k}");
                    for i in 0..TASK {
                        assert_eq!(x[i].to_bits(), n[i].to_bits(), "{k} {i}");
                    }
                }
                None => {
                    assert_eq!(solved, 0, "{k}");
                    refused += 1;
                }
            }
            // Two matrices side by side: each lane as alone.
            let other = &ms[(k * 5 + 3) % ms.len()];
            let pair = core::array::from_fn(|i| {
                core::array::from_fn(|j| F64x2::new([m[i][j], other[i][j]]))
            });
            let bb = b.map(|v| F64x2::new([v, -v]));
            let (xx, both) = cholesky_solve(pair, bb);
            let (y, solved_other) = cholesky_solve(*other, b.map(|v| -v));
            assert_eq!(both, solved | (solved_other << 1), "{k}");
            for i in 0..TASK {
                let [p, q] = xx[i].lanes();
                if solved == 1 {
                    assert_eq!(p.to_bits(), x[i].to_bits());
                }
                if solved_other == 1 {
                    assert_eq!(q.to_bits(), y[i].to_bits());
                }
            }
        }
        assert!(refused > 10 && refused < ms.len() / 2, "{refused} refused");
    }
    use crate::tasks::ball_in_cup::wam;
    use crate::{bundled, TaskId};

    /// The bundled Cartesian swing, offset to start with the cup upright
    /// 0.45 m in front of the shoulder and 0.1 m below it (the swing then
    /// rises 0.55 m, inside the arm's 0.91 m reach), tracked at 1 kHz under
    /// the 500 Hz law:
    /// largest and RMS cup-position error (m) and the largest tilt of the
    /// cup's axis (rad).
    fn track_swing() -> (f64, f64, f64) {
        let demo = bundled::teach_in(TaskId::BallInCup).unwrap();
        let arm = Arm::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
        let rest = JointVector::from(
            wam::inverse([0.45, 0.0, -0.1], [0.0, 0.0, 1.0], &wam::REST).unwrap(),
        );
        let law = OperationalSpace { gains: GAINS, rest };
        let start = arm.tool_position(&rest);
        let n = demo.time.len();
        let dt = demo.time[1] - demo.time[0];
        let at = |k: usize| {
            let k = k.min(n - 1);
            start + Vector3::from_fn(|i, _| demo.dofs[i].position[k])
        };
        let (mut q, mut qd) = (rest, JointVector::zeros());
        let (mut worst, mut square, mut tilt) = (0.0f64, 0.0, 0.0f64);
        for k in 0..n {
            let (prev, next) = (at(k.saturating_sub(1)), at(k + 1));
            let target = CupTarget {
                position: at(k),
                velocity: (next - prev) / (2.0 * dt),
                acceleration: (next - at(k) * 2.0 + prev) / (dt * dt),
            };
            let tau = law.torque(&arm, &q, &qd, &target).unwrap();
            for _ in 0..2 {
                let qdd = arm
                    .forward_dynamics(&q, &qd, &tau, 1.0, &TipLoad::default())
                    .unwrap();
                qd += qdd * (dt / 2.0);
                q += qd * (dt / 2.0);
            }
            let m = arm.tool_motion(&q, &qd, &JointVector::zeros());
            let e = (m.position - at(k)).norm();
            worst = worst.max(e);
            square += e * e;
            tilt = tilt.max(m.rotation.column(2).z.clamp(-1.0, 1.0).acos());
        }
        (worst, (square / n as f64).sqrt(), tilt)
    }

    #[test]
    fn the_cup_follows_the_swing_upright() {
        let (worst, rms, tilt) = track_swing();
        println!(
            "operational-space tracking of the swing: cup error worst {:.1} mm, RMS {:.1} mm, \
             largest tilt {:.2} deg",
            worst * 1e3,
            rms * 1e3,
            tilt.to_degrees()
        );
        assert!(worst > 0.0 && worst < 0.02, "worst {worst} m");
        assert!(tilt < 0.05, "tilt {tilt} rad");
    }

    #[test]
    fn a_non_finite_target_is_refused() {
        let arm = Arm::wam();
        let law = OperationalSpace {
            gains: GAINS,
            rest: JointVector::from(wam::REST),
        };
        let q = JointVector::from(wam::REST);
        let target = CupTarget {
            position: Vector3::new(f64::NAN, 0.0, 0.0),
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
        };
        assert_eq!(
            law.torque(&arm, &q, &JointVector::zeros(), &target),
            Err(Singular)
        );
    }
}
