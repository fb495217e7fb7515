//! The cup on a simulated WAM that tracks like a real arm: the core's
//! commands go through the robot's controller (joint PD with computed-torque
//! feedforward, [`super::joint_control`], or operational-space control of
//! the cup, [`super::operational_space`]), the arm's rigid-body dynamics
//! ([`super::dynamics`]) integrate at 1 kHz, and the ball's string pulls on
//! the cup, so the arm feels the ball.
//!
//! The cup and ball are light (about 0.05 kg together, the figure the
//! thesis's set-up suggests; our split: a 0.04 kg cup at its bottom centre,
//! which is the tool frame's origin, and a 0.01 kg ball, a 3 cm wooden ball).

use firmware_core::DesiredState;
use nalgebra::Vector3;

use super::dynamics::{
    Arm, Articulated, JointVector, Motion, Posture, TipLoad, ToolKinematics, DOFS,
};
use super::joint_control::{JointControl, JointTarget, WAM_JOINT_CONTROL};
use super::operational_space::{CupTarget, OperationalSpace, GAINS};
use super::physics::{CupMotion, Vec3};
use super::wam;

/// Mass of the cup, kg (assumption, see the module docs).
pub const CUP_MASS: f64 = 0.04;
/// Mass of the ball, kg (assumption, see the module docs).
pub const BALL_MASS: f64 = 0.01;
/// Physics steps per 2 ms control period: 1 kHz.
pub const SUBSTEPS: usize = 2;
/// The joint speed, rad/s, beyond which the arm stops for good (a safety
/// stop). It only catches a controller driving the model unstable, e.g.
/// coupling gains that command ever larger accelerations, before the state
/// overflows. At 50 rad/s it stopped the bundled joint-space swing, whose
/// cup tracks within 8.2 mm: some joint of the light wrist turns that fast
/// under Barrett's gains (which one is not yet measured). An assumption
/// (Barrett's safety
/// module stops the arm on velocity faults; its thresholds are
/// configuration, not published with the model).
pub const SAFETY_SPEED: f64 = 1_000.0;
/// Where the Cartesian task's cup coordinates have their origin in the
/// WAM's base frame: 0.45 m in front of the shoulder and 0.1 m below it,
/// so the bundled swing, which rises 0.55 m, stays well inside the arm's
/// 0.91 m reach (from the rest posture's 0.15 m height the swing would
/// stretch the arm into its singularity).
pub const CARTESIAN_ORIGIN: [f64; 3] = [0.45, 0.0, -0.1];

/// Where the inverse kinematics of the Cartesian task's start starts: the
/// posture that holds the cup upright at [`CARTESIAN_ORIGIN`] with the
/// wrist farthest from its singularity (`|sin q₆|` = 0.76, the best of 78
/// solutions from 180 seeds). The solution in the arm's vertical plane,
/// which [`wam::REST`] leads to, has `q₆` = −3.58, 0.44 rad from the
/// folded wrist where joints 5 and 7 are coaxial: a fast swing took the
/// wrist through it, joints 5 and 7 spun up to the safety stop (718 and
/// 909 rad/s), and PoWER's Cartesian shape stage never succeeded on 2 of
/// 20 tuning seeds, 30.2 % of its explorations 101–150 failing; from this
/// posture every seed succeeds and 1.2 % fail (`docs/tuning.md`).
pub const CARTESIAN_SEED: [f64; DOFS] = [-0.44, 1.41, 0.71, 2.33, -2.12, -2.28, 0.0];

/// How the robot turns the core's commands into torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Law {
    /// The WAM's joint controller; the commands are joint states.
    Joint(JointControl),
    /// Operational-space control; the commands are cup states relative to
    /// [`CARTESIAN_ORIGIN`].
    Cartesian(OperationalSpace),
}

impl Law {
    /// The cup's motion in the task's coordinates from the tool's.
    pub(super) fn cup_motion(&self, m: &ToolKinematics<f64>) -> CupMotion {
        let origin = match self {
            Law::Joint(_) => [0.0; 3],
            Law::Cartesian(_) => CARTESIAN_ORIGIN,
        };
        // The tool's rotation is by columns, the cup's by rows.
        let r = |i: usize, j: usize| m.rotation[j][i];
        CupMotion {
            position: core::array::from_fn(|k| m.position[k] - origin[k]),
            velocity: m.velocity,
            acceleration: m.acceleration,
            rotation: [
                [r(0, 0), r(0, 1), r(0, 2)],
                [r(1, 0), r(1, 1), r(1, 2)],
                [r(2, 0), r(2, 1), r(2, 2)],
            ],
            angular_velocity: m.angular_velocity,
        }
    }
}

/// What an [`ArmDrive`] is, beside what follows from it (its posture,
/// inertias and motion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct DriveState {
    pub(super) law: Law,
    pub(super) q: JointVector,
    pub(super) qd: JointVector,
    pub(super) qdd: JointVector,
    pub(super) tau: JointVector,
    pub(super) failed_periods: u32,
    pub(super) stopped: bool,
}

/// Why the arm cannot start.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DriveError {
    /// The start of the Cartesian movement is out of the arm's reach.
    #[error("the cup's start is out of the arm's reach: {0}")]
    Unreachable(#[from] wam::IkError),
    /// A start command is not finite.
    #[error("the start command is not finite")]
    NotFinite,
}

/// The arm, its controller and its state.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDrive {
    arm: Arm,
    law: Law,
    q: JointVector,
    /// The joints' rotations and the tool's pose at `q`, shared by the
    /// controller, the dynamics and the cup's pose until `q` changes.
    posture: Posture,
    /// The articulated-body inertias at `q`, shared by the
    /// operational-space law and the physics step; valid if
    /// `articulated_ok` (not at a non-finite posture).
    articulated: Box<Articulated>,
    articulated_ok: bool,
    /// The links' velocities and bias forces at `q, q̇`, shared the same
    /// way (and by the cup's motion).
    motion: Box<Motion>,
    qd: JointVector,
    qdd: JointVector,
    tau: JointVector,
    /// The control periods in which the law had no solution (the torque of
    /// the previous period was held).
    pub failed_periods: u32,
    /// The arm stopped for good: a step would have left it at a
    /// non-finite state or above [`SAFETY_SPEED`].
    pub stopped: bool,
}

impl ArmDrive {
    fn new(law: Law, q: JointVector) -> Self {
        let arm = Arm::wam().with_payload(CUP_MASS, [0.0; 3]);
        let posture = arm.posture(&q);
        let mut articulated = Box::new(Articulated::EMPTY);
        let articulated_ok = arm.articulated_into(&posture, &mut articulated);
        let qd = JointVector::zeros();
        let motion = Box::new(arm.motion(&posture, &qd));
        Self {
            articulated,
            articulated_ok,
            motion,
            posture,
            arm,
            law,
            q,
            qd,
            qdd: JointVector::zeros(),
            tau: JointVector::zeros(),
            failed_periods: 0,
            stopped: false,
        }
    }

    /// The arm under its joint controller, at rest at the joint positions
    /// of `start`.
    pub fn joint(start: &[DesiredState]) -> Result<Self, DriveError> {
        let q = JointVector::from_fn(|j, _| start.get(j).map_or(0.0, |s| f64::from(s.position)));
        if !q.iter().all(|v| v.is_finite()) {
            return Err(DriveError::NotFinite);
        }
        Ok(Self::new(Law::Joint(WAM_JOINT_CONTROL), q))
    }

    /// The arm under operational-space control, at rest with the cup
    /// upright at the cup position of `start` (relative to
    /// [`CARTESIAN_ORIGIN`]); the redundancy rests in that posture.
    pub fn cartesian(start: &[DesiredState]) -> Result<Self, DriveError> {
        let p = cup_position(start);
        if !p.iter().all(|v| v.is_finite()) {
            return Err(DriveError::NotFinite);
        }
        let q = JointVector::from(start_posture(p)?);
        let law = OperationalSpace {
            gains: GAINS,
            rest: q,
        };
        Ok(Self::new(Law::Cartesian(law), q))
    }

    /// Whether the articulated inertias at the posture exist (the
    /// operational-space law needs them).
    pub(super) fn articulated_ok(&self) -> bool {
        self.articulated_ok
    }

    /// The rigid-body model the drive integrates.
    pub(super) fn arm(&self) -> &Arm {
        &self.arm
    }

    /// Joint positions.
    pub fn q(&self) -> &JointVector {
        &self.q
    }

    /// The cup's motion now, in the task's coordinates (the Cartesian
    /// task's relative to [`CARTESIAN_ORIGIN`]).
    pub fn cup(&self) -> CupMotion {
        let qdd = self.qdd.into();
        let m = self.arm.tool_kinematics(&self.posture, &self.motion, &qdd);
        self.law.cup_motion(&m)
    }

    /// What the drive is, beside what follows from it.
    pub(super) fn state(&self) -> DriveState {
        DriveState {
            law: self.law,
            q: self.q,
            qd: self.qd,
            qdd: self.qdd,
            tau: self.tau,
            failed_periods: self.failed_periods,
            stopped: self.stopped,
        }
    }

    /// The drive in `state`, with the posture, inertias and motion that
    /// follow from it: those of the drive [`ArmDrive::state`] was taken
    /// from, bit for bit (the same functions of the same values).
    pub(super) fn from_state(state: DriveState) -> Self {
        let mut drive = Self::new(state.law, state.q);
        drive.qd = state.qd;
        drive.qdd = state.qdd;
        drive.tau = state.tau;
        drive.failed_periods = state.failed_periods;
        drive.stopped = state.stopped;
        drive
            .arm
            .motion_into(&drive.posture, &drive.qd, &mut drive.motion);
        drive
    }

    /// The controller's torque for this control period, from the core's
    /// `command`. A period without a solution keeps the last torque.
    pub fn command(&mut self, command: &[DesiredState]) {
        let tau = match &self.law {
            Law::Joint(control) => {
                let target = joint_target(command);
                Some(control.torque(&self.arm, &self.q, &self.qd, &target).tau)
            }
            Law::Cartesian(law) => {
                let target = cup_target(command);
                let a = &self.articulated;
                self.articulated_ok
                    .then(|| {
                        law.torque_in(
                            &self.arm,
                            &self.posture,
                            a,
                            &self.motion,
                            &self.q,
                            &self.qd,
                            &target,
                        )
                        .ok()
                    })
                    .flatten()
            }
        };
        match tau {
            Some(t) => self.tau = t,
            None => self.failed_periods = self.failed_periods.saturating_add(1),
        }
    }

    /// One physics step of `dt` with the string's acceleration of the ball
    /// `string` (world axes) pulling on the cup. A step that would leave
    /// the arm at a non-finite state or with a joint faster than
    /// [`SAFETY_SPEED`] stops it where it is, for the rest of the rollout.
    pub fn step(&mut self, dt: f64, string: Vec3) {
        if self.stopped {
            return;
        }
        let tip = string_load(string);
        let qdd = self.arm.accelerations(
            &self.posture,
            &self.articulated,
            &self.motion,
            &self.tau,
            1.0,
            &tip,
        );
        let qd = self.qd + qdd * dt;
        let q = self.q + qd * dt;
        let sane = sane_step(&qdd, &qd, &q);
        let posture = self.arm.posture(&q);
        if sane && self.arm.articulated_into(&posture, &mut self.articulated) {
            (self.q, self.qd, self.qdd, self.posture) = (q, qd, qdd, posture);
        } else {
            // The inertias may be half overwritten: refresh them at the
            // posture the arm stops in (finite, so they exist).
            self.articulated_ok = self
                .arm
                .articulated_into(&self.posture, &mut self.articulated);
            self.qd = JointVector::zeros();
            self.qdd = JointVector::zeros();
            self.stopped = true;
        }
        self.arm
            .motion_into(&self.posture, &self.qd, &mut self.motion);
    }
}

/// Whether a physics step to `q, q̇` with `q̈` leaves the arm at a finite
/// state with no joint faster than [`SAFETY_SPEED`].
pub(super) fn sane_step(qdd: &JointVector, qd: &JointVector, q: &JointVector) -> bool {
    qdd.iter().all(|v| v.is_finite())
        && qd.iter().all(|v| v.abs() <= SAFETY_SPEED)
        && q.iter().all(|v| v.is_finite())
}

/// The joint controller's target in the core's `command`.
pub(super) fn joint_target(command: &[DesiredState]) -> JointTarget {
    let f = |g: fn(&DesiredState) -> f32| {
        JointVector::from_fn(|j, _| command.get(j).map_or(0.0, |s| f64::from(g(s))))
    };
    JointTarget {
        q: f(|s| s.position),
        qd: f(|s| s.velocity),
        qdd: f(|s| s.acceleration),
    }
}

/// The operational-space law's target in the core's `command` (cup
/// coordinates relative to [`CARTESIAN_ORIGIN`]), in the base frame.
pub(super) fn cup_target(command: &[DesiredState]) -> CupTarget {
    let origin = Vector3::from(CARTESIAN_ORIGIN);
    let v = |g: fn(&DesiredState) -> f32| {
        Vector3::from_fn(|i, _| command.get(i).map_or(0.0, |s| f64::from(g(s))))
    };
    CupTarget {
        position: v(|s| s.position) + origin,
        velocity: v(|s| s.velocity),
        acceleration: v(|s| s.acceleration),
    }
}

/// The string's pull on the cup: the ball's mass times the acceleration
/// the string gives the ball, the other way.
pub(super) fn string_load(string: Vec3) -> TipLoad {
    TipLoad {
        force: -Vector3::from(string) * BALL_MASS,
        moment: Vector3::zeros(),
    }
}

fn cup_position(start: &[DesiredState]) -> Vec3 {
    let v = |i: usize| start.get(i).map_or(0.0, |s| f64::from(s.position));
    [v(0), v(1), v(2)]
}

/// The posture holding the cup upright at `p` (task coordinates), by
/// inverse kinematics from [`CARTESIAN_SEED`]. Every rollout of a policy
/// starts at the same place, so the last answer is kept per thread: the
/// solve costs more than a whole rollout.
fn start_posture(p: Vec3) -> Result<[f64; DOFS], wam::IkError> {
    use std::cell::Cell;
    thread_local! {
        static LAST: Cell<Option<([u64; 3], [f64; DOFS])>> = const { Cell::new(None) };
    }
    let key = p.map(f64::to_bits);
    if let Some((k, q)) = LAST.with(Cell::get) {
        if k == key {
            return Ok(q);
        }
    }
    let target = [
        p[0] + CARTESIAN_ORIGIN[0],
        p[1] + CARTESIAN_ORIGIN[1],
        p[2] + CARTESIAN_ORIGIN[2],
    ];
    let q = wam::inverse(target, [0.0, 0.0, 1.0], &CARTESIAN_SEED)?;
    LAST.with(|c| c.set(Some((key, q))));
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cartesian_start_holds_the_cup_upright_with_the_wrist_away_from_its_singularity() {
        let q = start_posture([0.0; 3]).unwrap();
        // Joints 5 and 7 are coaxial at q₆ = 0 and ±π.
        assert!(q[5].sin().abs() > 0.7, "q₆ = {}", q[5]);
        let (p, r) = wam::forward(&q);
        for (p, o) in p.iter().zip(CARTESIAN_ORIGIN) {
            assert!((p - o).abs() < 1e-9, "{p} {o}");
        }
        assert!(wam::axis(&r)[2] > 1.0 - 1e-9, "the cup is upright");
        // The in-plane solution the rest posture leads to is not.
        let planar = wam::inverse(CARTESIAN_ORIGIN, [0.0, 0.0, 1.0], &wam::REST).unwrap();
        assert!(planar[5].sin().abs() < 0.5, "q₆ = {}", planar[5]);
    }
}
