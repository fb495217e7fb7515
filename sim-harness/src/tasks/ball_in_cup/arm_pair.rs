//! Two rollouts' arms side by side in the lanes of one vector
//! ([`super::lanes::F64x2`]): what two [`ArmDrive`]s do, in less time
//! than one after the other.
//!
//! The arm's recursions are chains from link to link of 3-vector
//! operations, which one rollout cannot fill the vector unit with; two
//! independent rollouts can, one per lane. Each lane holds the bits its
//! rollout's own [`ArmDrive`] would (the same generic code, and lane
//! operations that are the scalar ones; tested below). What differs
//! between rollouts by branching rather than by arithmetic is done lane by
//! lane in `f64` with the scalar code: which rotation the string's load
//! skips, the controller's saturation and its checks, the Cholesky
//! factor's pivots of the operational-space law. A step after which
//! either arm would stop (a non-finite state, or a joint past the safety
//! speed) is not taken: the pair is then split back into its two drives
//! ([`ArmPair::unzip`]), which take the step on their own and go on.

use firmware_core::DesiredState;

use super::arm_drive::{
    cup_target, joint_target, sane_step, string_load, ArmDrive, DriveState, Law,
};
use super::dynamics::{Arm, Articulated, JointVector, Motion, Posture, DOFS};
use super::joint_control::Torque;
use super::lanes::{F64x2, Lane};
use super::operational_space::{torque_of, LawState};
use super::physics::{CupMotion, Vec3};

/// Two arms under the same kind of controller, in lanes.
#[derive(Debug, Clone)]
pub(crate) struct ArmPair {
    /// The same in both lanes.
    arm: Arm<F64x2>,
    laws: [Law; 2],
    q: [F64x2; DOFS],
    qd: [F64x2; DOFS],
    qdd: [F64x2; DOFS],
    tau: [F64x2; DOFS],
    posture: Posture<F64x2>,
    articulated: Articulated<F64x2>,
    motion: Motion<F64x2>,
    failed_periods: [u32; 2],
}

/// Lane `l` of each joint's value.
fn lane(v: &[F64x2; DOFS], l: usize) -> JointVector {
    JointVector::from_fn(|j, _| v[j].lane(l))
}

/// The two drives' values of each joint, in lanes.
fn lanes(a: &JointVector, b: &JointVector) -> [F64x2; DOFS] {
    core::array::from_fn(|j| F64x2::new([a[j], b[j]]))
}

impl ArmPair {
    /// `a` and `b` side by side: `None` unless both are under the same
    /// joint controller or both under operational-space control, and
    /// neither has stopped.
    pub(crate) fn zip(a: &ArmDrive, b: &ArmDrive) -> Option<Self> {
        let (sa, sb) = (a.state(), b.state());
        let alike = match (sa.law, sb.law) {
            (Law::Joint(x), Law::Joint(y)) => x == y,
            (Law::Cartesian(x), Law::Cartesian(y)) => {
                x.gains == y.gains && a.articulated_ok() && b.articulated_ok()
            }
            _ => false,
        };
        if !alike || sa.stopped || sb.stopped {
            return None;
        }
        if a.arm() != b.arm() {
            return None;
        }
        let arm = a.arm().splat::<F64x2>();
        let q = lanes(&sa.q, &sb.q);
        let qd = lanes(&sa.qd, &sb.qd);
        let posture = arm.posture_of(&q);
        let mut articulated = Articulated::EMPTY;
        if !arm.articulated_of_into(&posture, &mut articulated) {
            return None;
        }
        let mut motion = Motion::EMPTY;
        arm.velocity_pass_at(&posture, &qd, &mut motion);
        Some(Self {
            arm,
            laws: [sa.law, sb.law],
            q,
            qd,
            qdd: lanes(&sa.qdd, &sb.qdd),
            tau: lanes(&sa.tau, &sb.tau),
            posture,
            articulated,
            motion,
            failed_periods: [sa.failed_periods, sb.failed_periods],
        })
    }

    /// The two drives, each as it would be had it run alone.
    pub(crate) fn unzip(&self) -> [ArmDrive; 2] {
        [0, 1].map(|l| {
            ArmDrive::from_state(DriveState {
                law: self.laws[l],
                q: lane(&self.q, l),
                qd: lane(&self.qd, l),
                qdd: lane(&self.qdd, l),
                tau: lane(&self.tau, l),
                failed_periods: self.failed_periods[l],
                stopped: false,
            })
        })
    }

    /// [`ArmDrive::command`] of both: under the joint controller its model
    /// torque (the inverse dynamics of the desired motion) in lanes, its
    /// feedback lane by lane; under operational-space control the law in
    /// lanes.
    pub(crate) fn command(&mut self, commands: [&[DesiredState]; 2]) {
        let control = match self.laws {
            [Law::Joint(control), Law::Joint(_)] => control,
            _ => return self.command_cartesian(commands),
        };
        let targets = commands.map(joint_target);
        let [(qd_a, qdd_a), (qd_b, qdd_b)] = targets.map(|t| control.feedforward_motion(&t));
        let model = self.arm.unloaded_inverse_dynamics(
            &lanes(&targets[0].q, &targets[1].q),
            &lanes(&qd_a, &qd_b),
            &lanes(&qdd_a, &qdd_b),
            1.0,
        );
        let torque = |l: usize| {
            let target = &targets[l];
            if !target.is_finite() {
                return Torque::NONE;
            }
            let (q, qd) = (lane(&self.q, l), lane(&self.qd, l));
            control.with_feedback(lane(&model, l), &q, &qd, target)
        };
        let (a, b) = (torque(0), torque(1));
        self.tau = lanes(&a.tau, &b.tau);
    }

    /// [`ArmDrive::command`] of both under operational-space control, the
    /// law in lanes ([`torque_of`]): a lane whose law has no solution this
    /// period keeps its last torque.
    fn command_cartesian(&mut self, commands: [&[DesiredState]; 2]) {
        let [Law::Cartesian(a), Law::Cartesian(b)] = self.laws else {
            return;
        };
        let state = LawState {
            posture: &self.posture,
            articulated: &self.articulated,
            motion: &self.motion,
            q: &self.q,
            qd: &self.qd,
        };
        let rest = lanes(&a.rest, &b.rest);
        let targets = commands.map(cup_target);
        let (tau, solved) = torque_of(&a.gains, &rest, &self.arm, &state, &targets);
        if solved == 0b11 {
            self.tau = tau;
            return;
        }
        let held = [0, 1].map(|l| {
            if solved & (1 << l) != 0 {
                lane(&tau, l)
            } else {
                self.failed_periods[l] = self.failed_periods[l].saturating_add(1);
                lane(&self.tau, l)
            }
        });
        self.tau = lanes(&held[0], &held[1]);
    }

    /// [`ArmDrive::step`] of both, each with its ball's string: `true` if
    /// both took it; `false` if either would have stopped, and then
    /// neither did and the pair is to be split ([`ArmPair::unzip`]) for
    /// the drives to take the step alone.
    pub(crate) fn step(&mut self, dt: f64, strings: [Vec3; 2]) -> bool {
        let tips = strings.map(string_load);
        let wrench = self.arm.tip_wrenches(&self.posture, &tips);
        let qdd = self.arm.accelerations_of(
            &self.posture,
            &self.articulated,
            &self.motion,
            &self.tau,
            1.0,
            &wrench,
        );
        let h = F64x2::splat(dt);
        let qd: [F64x2; DOFS] = core::array::from_fn(|j| self.qd[j] + qdd[j] * h);
        let q: [F64x2; DOFS] = core::array::from_fn(|j| self.q[j] + qd[j] * h);
        let sane = (0..2).all(|l| sane_step(&lane(&qdd, l), &lane(&qd, l), &lane(&q, l)));
        if !sane {
            return false;
        }
        // A failed step leaves the posture and inertias half written, and
        // the pair is split from its joint state alone, which is not.
        self.arm.posture_into(&q, &mut self.posture);
        if !self
            .arm
            .articulated_of_into(&self.posture, &mut self.articulated)
        {
            return false;
        }
        (self.q, self.qd, self.qdd) = (q, qd, qdd);
        self.arm
            .velocity_pass_at(&self.posture, &self.qd, &mut self.motion);
        true
    }

    /// [`ArmDrive::cup`] of both.
    pub(crate) fn cups(&self) -> [CupMotion; 2] {
        let m = self
            .arm
            .tool_kinematics(&self.posture, &self.motion, &self.qdd);
        [
            self.laws[0].cup_motion(&m.lane(0)),
            self.laws[1].cup_motion(&m.lane(1)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Commands of a joint-space swing about `start`, different per `k`.
    fn command(start: &[f64; DOFS], tick: usize, k: usize) -> Vec<DesiredState> {
        let t = tick as f32 * 0.002;
        (0..DOFS)
            .map(|j| {
                let w = 3.0 + j as f32 + k as f32 * 0.7;
                let a = 0.3 / (1.0 + j as f32);
                DesiredState {
                    position: start[j] as f32 + a * (w * t).sin(),
                    velocity: a * w * (w * t).cos(),
                    acceleration: -a * w * w * (w * t).sin(),
                }
            })
            .collect()
    }

    fn start(k: usize) -> [f64; DOFS] {
        let rest = super::super::wam::REST;
        core::array::from_fn(|j| rest[j] + 0.05 * k as f64 * (j as f64 - 3.0))
    }

    fn drive(k: usize) -> ArmDrive {
        let s = start(k);
        let cmd: Vec<DesiredState> = s
            .iter()
            .map(|&q| DesiredState {
                position: q as f32,
                ..DesiredState::default()
            })
            .collect();
        ArmDrive::joint(&cmd).unwrap()
    }

    fn bits(c: &CupMotion) -> Vec<u64> {
        let mut v: Vec<u64> = Vec::new();
        for x in [c.position, c.velocity, c.acceleration, c.angular_velocity] {
            v.extend(x.map(f64::to_bits));
        }
        for r in c.rotation {
            v.extend(r.map(f64::to_bits));
        }
        v
    }

    #[test]
    fn each_lane_is_its_drive_alone_bit_for_bit() {
        let mut alone = [drive(0), drive(1)];
        let mut pair = ArmPair::zip(&alone[0], &alone[1]).unwrap();
        let starts = [start(0), start(1)];
        let mut strings = [[0.0, 0.0, 0.0], [0.1, -0.2, 9.0]];
        for tick in 0..400 {
            let cmds = [command(&starts[0], tick, 0), command(&starts[1], tick, 1)];
            for (d, c) in alone.iter_mut().zip(&cmds) {
                d.command(c);
            }
            pair.command([&cmds[0], &cmds[1]]);
            for _ in 0..2 {
                for (d, s) in alone.iter_mut().zip(strings) {
                    d.step(0.001, s);
                }
                assert!(pair.step(0.001, strings), "tick {tick}");
                let cups = pair.cups();
                for (l, d) in alone.iter().enumerate() {
                    assert_eq!(bits(&cups[l]), bits(&d.cup()), "tick {tick} lane {l}");
                }
                // A string that pulls in some steps and not in others.
                strings[0] = if tick % 3 == 0 {
                    [0.0; 3]
                } else {
                    [0.3, 0.1, 8.0]
                };
            }
        }
        let split = pair.unzip();
        for (l, d) in split.iter().enumerate() {
            assert_eq!(d.state(), alone[l].state(), "lane {l}");
            assert_eq!(bits(&d.cup()), bits(&alone[l].cup()));
        }
    }

    #[test]
    fn a_step_either_arm_would_stop_at_is_left_to_the_drives_alone() {
        let mut alone = [drive(0), drive(1)];
        let mut pair = ArmPair::zip(&alone[0], &alone[1]).unwrap();
        // Lane 1 told to accelerate without bound: its safety stop comes.
        let wild: Vec<DesiredState> = start(1)
            .iter()
            .map(|&q| DesiredState {
                position: q as f32 + 50.0,
                velocity: 1e4,
                acceleration: 1e7,
            })
            .collect();
        let calm = command(&start(0), 0, 0);
        let mut split = None;
        for tick in 0..200 {
            alone[0].command(&calm);
            alone[1].command(&wild);
            pair.command([&calm, &wild]);
            if !pair.step(0.001, [[0.0; 3]; 2]) {
                split = Some(tick);
                break;
            }
            for d in alone.iter_mut() {
                d.step(0.001, [0.0; 3]);
            }
        }
        let tick = split.expect("the wild arm stops");
        // Split, the drives take the step the pair did not.
        let mut drives = pair.unzip();
        for (d, a) in drives.iter_mut().zip(alone.iter_mut()) {
            d.step(0.001, [0.0; 3]);
            a.step(0.001, [0.0; 3]);
            assert_eq!(d.state(), a.state(), "tick {tick}");
        }
        assert!(drives[1].stopped && !drives[0].stopped);
    }
}
