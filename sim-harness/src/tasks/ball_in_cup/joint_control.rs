//! The WAM's own joint controller and the arm it drives: what turns the
//! core's desired joint position, velocity and acceleration into motion on a
//! robot that does not track perfectly.
//!
//! Every 2 ms (the robot's 500 Hz loop) the controller computes
//! `τ = ID(q_d, q̇_d, q̈_d) + sat(K_p (q_d − q) + K_d (q̇_d − q̇))`: the
//! computed-torque feedforward of the rigid-body model (without the ball,
//! which the robot does not know about) plus Barrett's shipped PD gains,
//! whose output is saturated at Barrett's limits. The torque is held for the
//! period while the physics integrates at 1 kHz (semi-implicit Euler) with
//! whatever acts on the tool, e.g. the string's pull.
//!
//! Where the limits apply: in libbarrett the figures (25, 20, 15, 15, 5, 5,
//! 5 N·m) are the joint position controller's `control_signal_limits`, a
//! bound on the feedback's output, and the model's torque is added after it.
//! As a bound on the total they could not even hold the arm: gravity alone
//! needs 21.4 N·m at joint 2 in the swing's start posture, above its 20 N·m.
//! The motors' own limits are not published with the model and are not
//! applied. The integral gains Barrett ships are left out: over a 1.6 s
//! swing they add little and wind up against the saturation.

use super::dynamics::{Arm, JointVector, TipLoad, DOFS};

/// Joint PD gains and torque limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointControl {
    /// Position gains, N·m/rad.
    pub kp: [f64; DOFS],
    /// Velocity gains, N·m·s/rad.
    pub kd: [f64; DOFS],
    /// Limits of the feedback torque, N·m (symmetric).
    pub torque_limit: [f64; DOFS],
    /// What the model adds to the feedback.
    pub feedforward: Feedforward,
}

/// The model-based torque added to the PD feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feedforward {
    /// The rigid-body inverse dynamics of the desired motion.
    ComputedTorque,
    /// Only the gravity torque at the desired position (what a WAM does
    /// with gravity compensation on and no dynamic model).
    Gravity,
}

/// Barrett's shipped position-control gains and torque limits
/// (libbarrett `wam7w.conf`).
pub const WAM_JOINT_CONTROL: JointControl = JointControl {
    kp: [900.0, 2500.0, 600.0, 500.0, 50.0, 50.0, 8.0],
    kd: [10.0, 20.0, 5.0, 2.0, 0.5, 0.5, 0.05],
    torque_limit: [25.0, 20.0, 15.0, 15.0, 5.0, 5.0, 5.0],
    feedforward: Feedforward::ComputedTorque,
};

/// A desired joint state: position, velocity, acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTarget {
    /// Position, rad.
    pub q: JointVector,
    /// Velocity, rad/s.
    pub qd: JointVector,
    /// Acceleration, rad/s².
    pub qdd: JointVector,
}

/// The controller's torque for one period and which joints' feedback saturated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Torque {
    /// Joint torques, N·m.
    pub tau: JointVector,
    /// Joints whose feedback was clipped, one bit per joint (joint 1 in bit 0).
    pub saturated: u8,
}

impl JointControl {
    /// The torque for `target` at the measured `q, q̇`. A non-finite
    /// target gets no torque at all rather than a non-finite one.
    pub fn torque(
        &self,
        arm: &Arm,
        q: &JointVector,
        qd: &JointVector,
        target: &JointTarget,
    ) -> Torque {
        if !target.is_finite() {
            return Torque::NONE;
        }
        let (qd_ff, qdd_ff) = self.feedforward_motion(target);
        let model = arm.inverse_dynamics(&target.q, &qd_ff, &qdd_ff, 1.0, &TipLoad::default());
        self.with_feedback(model, q, qd, target)
    }

    /// The desired velocity and acceleration the model's torque is of.
    pub(crate) fn feedforward_motion(&self, target: &JointTarget) -> (JointVector, JointVector) {
        match self.feedforward {
            Feedforward::ComputedTorque => (target.qd, target.qdd),
            Feedforward::Gravity => (JointVector::zeros(), JointVector::zeros()),
        }
    }

    /// The model's torque `model` for the finite `target` plus the
    /// saturated PD feedback at `q, q̇`; no torque if the sum is not finite.
    pub(crate) fn with_feedback(
        &self,
        mut tau: JointVector,
        q: &JointVector,
        qd: &JointVector,
        target: &JointTarget,
    ) -> Torque {
        let mut saturated = 0u8;
        for j in 0..DOFS {
            let feedback = self.kp[j] * (target.q[j] - q[j]) + self.kd[j] * (target.qd[j] - qd[j]);
            let limit = self.torque_limit[j];
            let clipped = feedback.clamp(-limit, limit);
            if clipped != feedback {
                saturated |= 1 << j;
            }
            tau[j] += clipped;
        }
        if tau.iter().all(|x| x.is_finite()) {
            Torque { tau, saturated }
        } else {
            Torque::NONE
        }
    }
}

impl JointTarget {
    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        let finite = |v: &JointVector| v.iter().all(|x| x.is_finite());
        finite(&self.q) && finite(&self.qd) && finite(&self.qdd)
    }
}

impl Torque {
    /// No torque on any joint.
    pub const NONE: Self = Self {
        tau: JointVector::from_array_storage(nalgebra::ArrayStorage([[0.0; DOFS]])),
        saturated: 0,
    };
}

/// The arm under its joint controller: state, the torque held for the
/// current control period, and the acceleration of the last physics step.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingArm {
    arm: Arm,
    control: JointControl,
    q: JointVector,
    qd: JointVector,
    qdd: JointVector,
    torque: Torque,
}

/// Physics steps per control period (1 kHz under the 500 Hz loop).
pub const SUBSTEPS: usize = 2;

impl TrackingArm {
    /// The arm at rest at `q`.
    pub fn at_rest(arm: Arm, control: JointControl, q: JointVector) -> Self {
        Self {
            arm,
            control,
            q,
            qd: JointVector::zeros(),
            qdd: JointVector::zeros(),
            torque: Torque {
                tau: JointVector::zeros(),
                saturated: 0,
            },
        }
    }

    /// Joint positions.
    pub fn q(&self) -> &JointVector {
        &self.q
    }

    /// Joint velocities.
    pub fn qd(&self) -> &JointVector {
        &self.qd
    }

    /// Joint accelerations of the last physics step.
    pub fn qdd(&self) -> &JointVector {
        &self.qdd
    }

    /// The torque held for this control period.
    pub fn torque(&self) -> &Torque {
        &self.torque
    }

    /// The rigid-body model.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// Starts a control period: the controller reads the joints and sets
    /// the torque for `target`.
    pub fn command(&mut self, target: &JointTarget) {
        self.torque = self.control.torque(&self.arm, &self.q, &self.qd, target);
    }

    /// One physics step of `dt` under the held torque with `tip` acting on
    /// the tool. A step the model cannot take (non-finite state) leaves the
    /// arm where it was, at rest, and returns `false`.
    pub fn integrate(&mut self, dt: f64, tip: &TipLoad) -> bool {
        match self
            .arm
            .forward_dynamics(&self.q, &self.qd, &self.torque.tau, 1.0, tip)
            .filter(|a| a.iter().all(|v| v.is_finite()))
        {
            Some(qdd) => {
                self.qdd = qdd;
                self.qd += qdd * dt;
                self.q += self.qd * dt;
                true
            }
            None => {
                self.qd = JointVector::zeros();
                self.qdd = JointVector::zeros();
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bundled;
    use crate::TaskId;

    /// The bundled joint-space swing as 2 ms targets: positions from the
    /// file, velocities and accelerations by central differences.
    fn swing() -> Vec<JointTarget> {
        let demo = bundled::teach_in(TaskId::BallInCupJoint).unwrap();
        let n = demo.time.len();
        let dt = demo.time[1] - demo.time[0];
        let at = |k: usize| JointVector::from_fn(|j, _| demo.dofs[j].position[k.min(n - 1)]);
        (0..n)
            .map(|k| {
                let (prev, next) = (at(k.saturating_sub(1)), at(k + 1));
                JointTarget {
                    q: at(k),
                    qd: (next - prev) / (2.0 * dt),
                    qdd: (next - at(k) * 2.0 + prev) / (dt * dt),
                }
            })
            .collect()
    }

    /// Largest and RMS joint tracking error over the swing, rad, and the
    /// control periods in which some joint's feedback saturated.
    fn track(control: JointControl) -> (f64, f64, usize) {
        let targets = swing();
        let arm = Arm::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
        let mut robot = TrackingArm::at_rest(arm, control, targets[0].q);
        let (mut worst, mut square, mut saturated) = (0.0f64, 0.0, 0);
        for target in &targets {
            robot.command(target);
            saturated += usize::from(robot.torque().saturated != 0);
            for _ in 0..SUBSTEPS {
                assert!(robot.integrate(0.002 / SUBSTEPS as f64, &TipLoad::default()));
            }
            let e = (robot.q() - target.q).abs().max();
            worst = worst.max(e);
            square += e * e;
        }
        (worst, (square / targets.len() as f64).sqrt(), saturated)
    }

    #[test]
    fn the_feedback_stays_within_its_limits_and_non_finite_targets_give_no_torque() {
        let arm = Arm::wam();
        let q = JointVector::zeros();
        let wild = JointTarget {
            q: JointVector::from_element(3.0),
            qd: JointVector::from_element(-40.0),
            qdd: JointVector::from_element(1e3),
        };
        let t = WAM_JOINT_CONTROL.torque(&arm, &q, &q, &wild);
        let model = arm.inverse_dynamics(&wild.q, &wild.qd, &wild.qdd, 1.0, &TipLoad::default());
        for j in 0..DOFS {
            let feedback = t.tau[j] - model[j];
            assert!(feedback.abs() <= WAM_JOINT_CONTROL.torque_limit[j] + 1e-9);
        }
        assert_eq!(t.saturated, 0x7f);
        let nan = JointTarget {
            q: JointVector::from_element(f64::NAN),
            ..wild
        };
        let t = WAM_JOINT_CONTROL.torque(&arm, &q, &q, &nan);
        assert!(t.tau.iter().all(|v| *v == 0.0));
    }

    #[test]
    fn the_computed_torque_feedforward_is_what_makes_the_swing_track() {
        let (with_worst, with_rms, saturated) = track(WAM_JOINT_CONTROL);
        let (gravity_worst, gravity_rms, _) = track(JointControl {
            feedforward: Feedforward::Gravity,
            ..WAM_JOINT_CONTROL
        });
        println!(
            "swing tracking: computed torque worst {with_worst:.2e} rad, RMS {with_rms:.2e} rad \
             ({saturated} saturated periods); gravity compensation only: worst \
             {gravity_worst:.2e} rad, RMS {gravity_rms:.2e} rad"
        );
        // Not perfect (the torque is held over the period, the model is
        // integrated at 1 kHz) but far better than gravity compensation
        // with PD, which lags the fast swing.
        assert!(with_worst > 0.0);
        assert!(
            with_worst < 0.2 * gravity_worst,
            "{with_worst} vs {gravity_worst}"
        );
    }
}
