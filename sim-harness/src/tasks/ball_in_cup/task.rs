//! The ball-in-a-cup tasks: the cup moved by three Cartesian primitives
//! (`ball-in-cup`, §4.5) or by the seven joint primitives of a Barrett WAM
//! (`ball-in-cup-joint`, §4.4), with the ball on its string.
//!
//! - Cartesian variant: ideal operational-space tracking, i.e. the cup's
//!   position, velocity and acceleration are the primitives' desired ones
//!   (the thesis used an operational-space control law on a simulated arm;
//!   perfect tracking isolates the learning problem from that controller).
//! - Joint variant: ideal joint tracking, the cup's pose from the WAM's
//!   forward kinematics ([`super::wam`]) and its velocity and acceleration
//!   from the joint velocities and accelerations along the kinematics.
//! - The ball starts hanging at rest on a taut string below the cup, its
//!   initial position perturbed by `N(0, σ_p²)` in x and y and its velocity by
//!   `N(0, σ_v²)` in ẋ and ẏ, `σ_p = 0.01 m`, `σ_v = 0.1 m/s` (§4.5) times the
//!   perturbation scale (1 for training, 2 for the robustness test).
//! - Reward eq. 4.18: at the first tick where the ball's center passes the
//!   rim plane downwards, `exp(−α (x² + y²))` with `(x, y)` the ball's offset
//!   from the cup's axis in that plane, `α = 100` (§4.4) or `10000` (§4.5);
//!   zero everywhere else. Success: the ball is inside the cup at the end.
//! - The external variable for perceptual coupling is the ball's position and
//!   velocity relative to the cup, in world axes.

use firmware_core::DesiredState;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::arm_drive::{ArmDrive, SUBSTEPS};
use super::arm_pair::ArmPair;
use super::physics::{
    add, scale, sub, Ball, BallCupConstants, CupMotion, StepEvents, Vec3, IDENTITY, TOY,
};
use super::wam;
use crate::task::TaskId;
use crate::task::{
    plant_in_place, ExternalState, Outcome, Plant, PlantPair, RewardTransform, Task, TaskInfo,
    TaskLayout, TaskParameter,
};

/// Reward scaling `α` of eq. 4.18 in §4.4.
pub const ALPHA_JOINT: f64 = 100.0;
/// Reward scaling `α` of eq. 4.18 in §4.5.
pub const ALPHA_COUPLING: f64 = 10_000.0;
/// Standard deviation of the initial ball position perturbation in x and y, m (§4.5).
pub const POSITION_PERTURBATION: f64 = 0.01;
/// Standard deviation of the initial ball velocity perturbation in ẋ and ẏ, m/s (§4.5).
pub const VELOCITY_PERTURBATION: f64 = 0.1;

/// Which primitives move the cup.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// Three Cartesian primitives, x, y, z.
    Cartesian,
    /// Seven joint primitives of the WAM.
    Joint,
}

/// How the cup follows the core's commands.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Tracking {
    /// Perfectly: the cup (or the joints) move exactly as commanded (for
    /// comparison and fast tests; the task's constructors start here).
    Ideal,
    /// Through the WAM's controller and rigid-body dynamics at 1 kHz, with
    /// the string pulling on the cup ([`super::arm_drive`]): the plant the
    /// command line and the pipeline use unless told otherwise.
    #[default]
    Realistic,
}

impl Tracking {
    /// Every plant, in the order the command line lists them.
    pub const ALL: [Self; 2] = [Self::Realistic, Self::Ideal];

    /// The name on the command line and in files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Ideal => "ideal",
            Self::Realistic => "realistic",
        }
    }
}

impl core::fmt::Display for Tracking {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// A plant name that is neither `realistic` nor `ideal`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown tracking `{0}` (realistic, ideal)")]
pub struct UnknownTracking(pub String);

impl core::str::FromStr for Tracking {
    type Err = UnknownTracking;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|t| t.name() == s.trim())
            .ok_or_else(|| UnknownTracking(s.to_string()))
    }
}

/// A ball-in-a-cup task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallInCup {
    variant: Variant,
    /// How the cup follows the commands.
    pub tracking: Tracking,
    /// Reward scaling `α`.
    pub alpha: f64,
    /// Physical constants of the toy.
    pub toy: BallCupConstants,
    /// Rollout duration, s.
    pub duration: f64,
}

impl BallInCup {
    /// The Cartesian task of §4.5 with `α = 100`.
    pub const fn cartesian() -> Self {
        Self {
            variant: Variant::Cartesian,
            tracking: Tracking::Ideal,
            alpha: ALPHA_JOINT,
            toy: TOY,
            duration: super::demo::CARTESIAN_DURATION,
        }
    }

    /// The joint-space task of §4.4 with `α = 100`.
    pub const fn joint() -> Self {
        Self {
            variant: Variant::Joint,
            tracking: Tracking::Ideal,
            alpha: ALPHA_JOINT,
            toy: TOY,
            duration: super::demo::CARTESIAN_DURATION,
        }
    }

    /// The same task with reward scaling `alpha`.
    pub const fn with_alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }

    /// The same task with the cup following the commands as `tracking` says.
    pub const fn with_tracking(mut self, tracking: Tracking) -> Self {
        self.tracking = tracking;
        self
    }

    /// Which primitives move the cup.
    pub const fn variant(&self) -> Variant {
        self.variant
    }
}

impl BallInCup {
    /// How the cup follows the commands, and the constants of the arm when
    /// it is simulated, each with its source.
    fn tracking_parameters(&self) -> Vec<TaskParameter> {
        use super::arm_drive::{BALL_MASS, CARTESIAN_ORIGIN, CARTESIAN_SEED, CUP_MASS};
        use super::joint_control::WAM_JOINT_CONTROL as C;
        use super::operational_space::GAINS as G;
        let p = |name, value: String, source| TaskParameter {
            name,
            value,
            source,
        };
        match self.tracking {
            Tracking::Ideal => vec![p(
                "tracking",
                "ideal".into(),
                "our choice: the cup moves exactly as commanded, isolating learning from the controller",
            )],
            Tracking::Realistic => {
                use super::arm_drive::SUBSTEPS;
                use super::dynamics::{GRAVITY, WAM_LINKS};
                const INERTIAL: &str = "Barrett inertial specification (Sept. 2008), libbarrett wam7w.conf";
                let mut out = vec![
                    p("tracking", format!("realistic: WAM rigid-body dynamics (articulated-body algorithm) at {} Hz, semi-implicit Euler; the controller at 500 Hz", 500 * SUBSTEPS), "issue: physics at 1 kHz or faster; the WAM's 500 Hz loop"),
                    p("DH", "T = Rz(theta) Tz(d) Tx(a) Rx(alpha) per joint; tool plate alpha = +pi/2, home (0, -1.9, 0, 3.14, 0, 0, 0) rad".into(), "libbarrett wam7w.conf"),
                ];
                for (i, l) in WAM_LINKS.iter().enumerate() {
                    out.push(p(
                        LINK_NAMES[i],
                        format!(
                            "a {} m, alpha {:.4} rad, d {} m; mass {} kg; com {:?} m; I_xx,yy,zz,xy,xz,yz {:?} kg m^2",
                            l.a, l.alpha, l.d, l.mass, l.com, l.inertia
                        ),
                        INERTIAL,
                    ));
                }
                out.extend([
                    p("gravity", format!("{GRAVITY} m/s^2 along -z of the base"), "standard gravity"),
                    p("friction", "none; no rotor inertia".into(), "assumption: not in the published figures"),
                    p("safety stop", format!("the arm stops for good if a joint would pass {} rad/s or the state is not finite", super::arm_drive::SAFETY_SPEED), "assumption (the WAM's safety module stops on velocity faults; thresholds not published with the model)"),
                    p("cup, ball", format!("{CUP_MASS} kg at the tool origin, {BALL_MASS} kg on the string (pulls on the cup)"), "assumption (about 0.05 kg together)"),
                ]);
                out.extend(match self.variant {
                    Variant::Joint => vec![
                        p("joint control", "computed-torque feedforward (rigid-body model without the ball) + PD at 500 Hz, torque held over the period; integral gains left out".into(), "the robot's own controller (libbarrett); see joint_control.rs for why no ki"),
                        p("kp", format!("{:?} N m/rad", C.kp), "libbarrett wam7w.conf"),
                        p("kd", format!("{:?} N m s/rad", C.kd), "libbarrett wam7w.conf"),
                        p("feedback limits", format!("{:?} N m", C.torque_limit), "libbarrett control_signal_limits"),
                    ],
                    Variant::Cartesian => vec![
                        p("cup control", "acceleration-based operational space (cup position + tilt, yaw free), inertia-weighted pseudo-inverse, null-space posture term towards the start posture, at 500 Hz; model without the ball".into(), "Nakanishi et al. 2007"),
                        p("gains", format!("kp {} 1/s^2, kd {} 1/s; tilt {} / {}; posture {} / {}", G.kp, G.kd, G.kp_tilt, G.kd_tilt, G.kp_posture, G.kd_posture), "our choice: critically damped, 20 rad/s"),
                        p("origin", format!("{CARTESIAN_ORIGIN:?} m in the WAM's base frame"), "our choice: the swing stays inside the reach"),
                        p("start posture", format!("inverse kinematics from {CARTESIAN_SEED:?} rad, the cup upright at the origin"), "our choice: the wrist 0.86 rad from its singularity (q6 = 0, ±π), not 0.44 rad as in the arm's vertical plane"),
                    ],
                });
                out
            }
        }
    }
}

/// The parameter names of the WAM's links in [`BallInCup::info`].
const LINK_NAMES: [&str; 7] = [
    "link 1", "link 2", "link 3", "link 4", "link 5", "link 6", "link 7",
];

impl Task for BallInCup {
    fn layout(&self) -> TaskLayout {
        let (id, dofs) = match self.variant {
            Variant::Cartesian => (TaskId::BallInCup, 3),
            Variant::Joint => (TaskId::BallInCupJoint, 7),
        };
        TaskLayout {
            id,
            dofs,
            ext_dims: 3,
            duration: self.duration,
            kernels: 31,
            reward_transform: RewardTransform::None,
        }
    }

    fn info(&self) -> TaskInfo {
        let t = &self.toy;
        let p = |name, value: String, source| TaskParameter {
            name,
            value,
            source,
        };
        let (summary, section, dofs) = match self.variant {
            Variant::Cartesian => (
                match self.tracking {
                    Tracking::Ideal => "ball on a string caught in a cup moved by x, y, z primitives (ideal tracking)",
                    Tracking::Realistic => "ball on a string caught in a cup moved by x, y, z primitives through a WAM under operational-space control",
                },
                "§4.1.2, §4.5",
                vec!["cup_x".to_string(), "cup_y".into(), "cup_z".into()],
            ),
            Variant::Joint => (
                match self.tracking {
                    Tracking::Ideal => "ball on a string caught in a cup on a Barrett WAM moved by 7 joint primitives (ideal tracking)",
                    Tracking::Realistic => "ball on a string caught in a cup on a Barrett WAM moved by 7 joint primitives through its joint controller and dynamics",
                },
                "§4.1.2, §4.4",
                (1..=7).map(|j| format!("j{j}")).collect(),
            ),
        };
        TaskInfo::new(
            self.layout(),
            summary,
            section,
            dofs,
            vec![
                p("l0", format!("{} m", t.string_length), "§4.4 (40 cm string)"),
                p("K", format!("{} 1/s^2", t.stiffness), "our choice (eq. 4.2; thesis tuned to motion capture)"),
                p("D", format!("{} 1/s", t.damping), "our choice (eq. 4.2)"),
                p("theta", format!("{}", t.reflection), "§4.1.2 (eq. 4.12)"),
                p("cup", format!("radius {} m, depth {} m", t.cup_radius, t.cup_height), "our choice (common wooden toy)"),
                p("ball radius", format!("{} m", t.ball_radius), "our choice"),
                p("alpha", format!("{}", self.alpha), "eq. 4.18: 100 (§4.4) or 10000 (§4.5)"),
                p("perturbation", format!("sigma {POSITION_PERTURBATION} m (x, y), {VELOCITY_PERTURBATION} m/s (x', y') x scale"), "§4.5"),
                p("T", format!("{} s", self.duration), "our demonstration's length"),
            ]
            .into_iter()
            .chain(self.tracking_parameters())
            .collect(),
        )
    }

    fn plant(&self, rng: &mut ChaCha8Rng, perturbation_scale: f64) -> Box<dyn Plant> {
        Box::new(self.perturbed(rng, perturbation_scale))
    }

    fn plant_in<'s>(
        &self,
        rng: &mut ChaCha8Rng,
        perturbation_scale: f64,
        slot: &'s mut Option<Box<dyn Plant>>,
    ) -> &'s mut dyn Plant {
        plant_in_place(slot, self.perturbed(rng, perturbation_scale))
    }

    /// The realistic plant's arms run in lanes (`ArmPair`); the ideal
    /// plant has no arm.
    fn pairs_rollouts(&self) -> bool {
        self.tracking == Tracking::Realistic
    }
}

impl BallInCup {
    /// The plant of one rollout, its initial state drawn from `rng`.
    fn perturbed(&self, rng: &mut ChaCha8Rng, perturbation_scale: f64) -> BallInCupPlant {
        let mut draw = |sigma: f64| match Normal::new(0.0, sigma * perturbation_scale) {
            Ok(n) if sigma * perturbation_scale > 0.0 => n.sample(rng),
            _ => 0.0,
        };
        let perturbation = [draw(POSITION_PERTURBATION), draw(POSITION_PERTURBATION)];
        let velocity = [draw(VELOCITY_PERTURBATION), draw(VELOCITY_PERTURBATION)];
        BallInCupPlant {
            task: *self,
            perturbation,
            initial_velocity: velocity,
            ball: None,
            drive: None,
            string: [0.0; 3],
            cup: CupMotion::upright([0.0; 3], [0.0; 3], [0.0; 3]),
            crossing: None,
            rewarded: false,
        }
    }
}

struct BallInCupPlant {
    task: BallInCup,
    perturbation: [f64; 2],
    initial_velocity: [f64; 2],
    /// `None` until [`Plant::begin`] places the cup.
    ball: Option<Ball>,
    /// The arm, with realistic tracking, once [`Plant::begin`] placed it.
    drive: Option<ArmDrive>,
    /// The string's acceleration of the ball in the last physics step.
    string: Vec3,
    cup: CupMotion,
    crossing: Option<[f64; 2]>,
    rewarded: bool,
}

/// The first three commands (x, y, z; a missing one as zero).
fn xyz(d: &[DesiredState]) -> [DesiredState; 3] {
    match d {
        [x, y, z, ..] => [*x, *y, *z],
        _ => {
            let s = |i: usize| d.get(i).copied().unwrap_or_default();
            [s(0), s(1), s(2)]
        }
    }
}

/// One quantity of the three commands as a vector.
fn vec3(d: &[DesiredState; 3], f: impl Fn(&DesiredState) -> f32) -> Vec3 {
    [
        f64::from(f(&d[0])),
        f64::from(f(&d[1])),
        f64::from(f(&d[2])),
    ]
}

/// The first rim crossing of a tick's physics steps.
fn note(crossed: &mut Option<[f64; 2]>, events: &StepEvents) {
    if crossed.is_none() {
        *crossed = events.crossed_rim_downwards;
    }
}

impl BallInCupPlant {
    /// One physics step of `h` on the realistic plant: the arm's under the
    /// string's pull of the step before, then the ball's against the cup
    /// the arm moved.
    fn realistic_substep(&mut self, h: f64, crossed: &mut Option<[f64; 2]>) {
        if let Some(drive) = self.drive.as_mut() {
            drive.step(h, self.string);
            self.cup = drive.cup();
        }
        self.ball_substep(h, crossed);
    }

    /// The ball's part of a physics step of `h` on the realistic plant,
    /// against the cup just moved: the string's pull kept for the arm's
    /// next step, a crossing of the rim noted.
    fn ball_substep(&mut self, h: f64, crossed: &mut Option<[f64; 2]>) {
        if let Some(ball) = self.ball.as_mut() {
            let events = ball.step(&self.cup, &self.task.toy, h);
            self.string = events.string_acceleration;
            note(crossed, &events);
        }
    }

    /// The reward of a tick in which the ball first crossed the rim
    /// downwards at `crossed` (eq. 4.18, once a rollout).
    fn reward(&mut self, crossed: Option<[f64; 2]>) -> f64 {
        match crossed {
            Some([x, y]) if !self.rewarded => {
                self.rewarded = true;
                self.crossing = Some([x, y]);
                libm::exp(-self.task.alpha * (x * x + y * y))
            }
            _ => 0.0,
        }
    }

    fn cup_motion(variant: Variant, command: &[DesiredState]) -> CupMotion {
        let mut cup = CupMotion::upright([0.0; 3], [0.0; 3], [0.0; 3]);
        Self::set_cup_motion(variant, command, &mut cup);
        cup
    }

    /// [`Self::cup_motion`] written into `cup`, in place, so the 168-byte
    /// motion is not built and copied every tick. The Cartesian cup is
    /// upright: only its translation is written, over a `cup` that is
    /// already upright, as [`Self::cup_motion`] and `begin` leave it.
    #[inline]
    fn set_cup_motion(variant: Variant, command: &[DesiredState], cup: &mut CupMotion) {
        match variant {
            Variant::Cartesian => {
                debug_assert_eq!(cup.rotation, IDENTITY, "the Cartesian cup is upright");
                let d = xyz(command);
                cup.position = vec3(&d, |s| s.position);
                cup.velocity = vec3(&d, |s| s.velocity);
                cup.acceleration = vec3(&d, |s| s.acceleration);
            }
            Variant::Joint => {
                let mut q = [0.0; 7];
                let mut qd = [0.0; 7];
                let mut qdd = [0.0; 7];
                for (j, s) in command.iter().take(7).enumerate() {
                    q[j] = f64::from(s.position);
                    qd[j] = f64::from(s.velocity);
                    qdd[j] = f64::from(s.acceleration);
                }
                *cup = wam::cup_motion(&q, &qd, &qdd);
            }
        }
    }
}

impl Plant for BallInCupPlant {
    fn begin(&mut self, start: &[DesiredState]) {
        self.drive = match self.task.tracking {
            Tracking::Ideal => None,
            Tracking::Realistic => match self.task.variant {
                Variant::Joint => ArmDrive::joint(start).ok(),
                Variant::Cartesian => ArmDrive::cartesian(start).ok(),
            },
        };
        self.cup = match &self.drive {
            Some(drive) => drive.cup(),
            None => Self::cup_motion(self.task.variant, start),
        };
        let toy = self.task.toy;
        let [dx, dy] = self.perturbation;
        let below = -(toy.string_length * toy.string_length - dx * dx - dy * dy)
            .max(0.0)
            .sqrt();
        let [vx, vy] = self.initial_velocity;
        self.ball = Some(Ball {
            position: add(self.cup.position, [dx, dy, below]),
            velocity: add(self.cup.velocity, [vx, vy, 0.0]),
        });
    }

    fn external(&self) -> Option<ExternalState> {
        let ball = self.ball?;
        Some(ExternalState {
            position: sub(ball.position, self.cup.position),
            velocity: sub(ball.velocity, self.cup.velocity),
        })
    }

    fn step(&mut self, command: &[DesiredState], dt: f64, _tick: usize) -> f64 {
        if self.ball.is_none() {
            return 0.0;
        }
        let mut crossed = None;
        if let Some(drive) = self.drive.as_mut() {
            // The robot's controller reads the arm once per period; the
            // physics runs at 1 kHz, the string pulling on the cup with what
            // it did to the ball in the step before.
            drive.command(command);
            let h = dt / SUBSTEPS as f64;
            for _ in 0..SUBSTEPS {
                self.realistic_substep(h, &mut crossed);
            }
        } else {
            let Some(ball) = self.ball.as_mut() else {
                return 0.0;
            };
            Self::set_cup_motion(self.task.variant, command, &mut self.cup);
            // Contacts are resolved against the cup where it will be at the
            // end of the step: its position is moved there for the ball's
            // step and back, so the 168-byte motion is not copied.
            let now = self.cup.position;
            self.cup.position = add(now, scale(self.cup.velocity, dt));
            note(&mut crossed, &ball.step(&self.cup, &self.task.toy, dt));
            self.cup.position = now;
        }
        self.reward(crossed)
    }

    fn outcome(&self) -> Outcome {
        Outcome {
            success: Some(
                self.ball
                    .is_some_and(|b| b.is_inside(&self.cup, &self.task.toy)),
            ),
            miss_distance: self.crossing.map(|[x, y]| libm::hypot(x, y)),
        }
    }

    fn state_columns(&self) -> Vec<String> {
        ["cup_x", "cup_y", "cup_z", "ball_x", "ball_y", "ball_z"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn state(&self, out: &mut Vec<f64>) {
        out.extend(self.cup.position);
        match self.ball {
            Some(b) => out.extend(b.position),
            None => out.extend([f64::NAN; 3]),
        }
    }

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }

    fn with_pair(&mut self, other: &mut dyn Plant, f: &mut dyn FnMut(&mut dyn PlantPair)) -> bool {
        let Some(other) = other.as_any_mut().downcast_mut::<BallInCupPlant>() else {
            return false;
        };
        if self.ball.is_none() || other.ball.is_none() {
            return false;
        }
        let Some(arms) = self
            .drive
            .as_ref()
            .zip(other.drive.as_ref())
            .and_then(|(a, b)| ArmPair::zip(a, b))
        else {
            return false;
        };
        // The drives are the pair's until it is split.
        (self.drive, other.drive) = (None, None);
        let mut pair = Paired {
            plants: [self, other],
            arms: Some(arms),
        };
        f(&mut pair);
        pair.split();
        true
    }
}

/// Two realistic ball-in-cup plants whose arms run in lanes
/// ([`ArmPair`]) until either would stop; then each on its own.
struct Paired<'a> {
    plants: [&'a mut BallInCupPlant; 2],
    arms: Option<ArmPair>,
}

impl Paired<'_> {
    /// The arms back to their plants, each as it would be alone.
    fn split(&mut self) {
        if let Some(arms) = self.arms.take() {
            for (plant, drive) in self.plants.iter_mut().zip(arms.unzip()) {
                plant.drive = Some(drive);
            }
        }
    }
}

impl PlantPair for Paired<'_> {
    fn external(&self, lane: usize) -> Option<ExternalState> {
        self.plants.get(lane).and_then(|p| p.external())
    }

    fn step(&mut self, commands: [&[DesiredState]; 2], dt: f64, tick: usize) -> [f64; 2] {
        let Some(arms) = self.arms.as_mut() else {
            let [a, b] = &mut self.plants;
            return [a.step(commands[0], dt, tick), b.step(commands[1], dt, tick)];
        };
        arms.command(commands);
        let h = dt / SUBSTEPS as f64;
        let mut crossed = [None, None];
        for _ in 0..SUBSTEPS {
            let strings = [self.plants[0].string, self.plants[1].string];
            let stepped = self.arms.as_mut().is_some_and(|a| a.step(h, strings));
            match self.arms.as_ref() {
                Some(arms) if stepped => {
                    for (plant, cup) in self.plants.iter_mut().zip(arms.cups()) {
                        plant.cup = cup;
                    }
                }
                _ => {
                    // Either arm would stop: each takes the step alone,
                    // and the rest of the rollout too.
                    self.split();
                    for (plant, crossed) in self.plants.iter_mut().zip(crossed.iter_mut()) {
                        plant.realistic_substep(h, crossed);
                    }
                    continue;
                }
            }
            for (plant, crossed) in self.plants.iter_mut().zip(crossed.iter_mut()) {
                plant.ball_substep(h, crossed);
            }
        }
        let [a, b] = &mut self.plants;
        [a.reward(crossed[0]), b.reward(crossed[1])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracking_names_parse_back_and_ideal_is_the_default() {
        for t in Tracking::ALL {
            assert_eq!(t.name().parse::<Tracking>(), Ok(t));
            assert_eq!(t.to_string(), t.name());
        }
        assert_eq!(
            "perfect".parse::<Tracking>(),
            Err(UnknownTracking("perfect".into()))
        );
        assert_eq!(Tracking::default(), Tracking::Realistic);
        assert_eq!(BallInCup::cartesian().tracking, Tracking::Ideal);
        assert_eq!(BallInCup::joint().tracking, Tracking::Ideal);
    }

    #[test]
    fn a_controller_driven_unstable_stops_the_arm_and_every_reward_stays_finite() {
        // Commands no swing gives: the cup (or the joints) told to
        // accelerate at 10⁵ m/s² (rad/s²) in alternating directions.
        use rand::SeedableRng;
        for task in [BallInCup::cartesian(), BallInCup::joint()] {
            let task = task.with_tracking(Tracking::Realistic);
            let dofs = task.info().dofs.len();
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let mut plant = task.plant(&mut rng, 1.0);
            let start = demo_start(task.variant());
            plant.begin(&start[..dofs]);
            for tick in 0..800 {
                let sign = if (tick / 50) % 2 == 0 { 1.0 } else { -1.0 };
                let command: Vec<DesiredState> = start[..dofs]
                    .iter()
                    .map(|s| DesiredState {
                        acceleration: sign * 1e5,
                        ..*s
                    })
                    .collect();
                let reward = plant.step(&command, crate::task::DT, tick);
                assert!(reward.is_finite(), "{:?} tick {tick}", task.variant());
            }
            let mut state = Vec::new();
            plant.state(&mut state);
            assert!(state.iter().all(|v| v.is_finite()), "{state:?}");
        }
    }

    /// The bundled swing's start as a command.
    fn demo_start(variant: Variant) -> Vec<DesiredState> {
        let demo = match variant {
            Variant::Cartesian => super::super::demo::cartesian(),
            Variant::Joint => super::super::demo::joint().unwrap(),
        };
        demo.dofs
            .iter()
            .map(|d| DesiredState {
                position: d.position[0] as f32,
                ..DesiredState::default()
            })
            .collect()
    }

    #[test]
    fn the_realistic_plant_lists_every_link_with_its_source() {
        for task in [BallInCup::cartesian(), BallInCup::joint()] {
            let info = task.with_tracking(Tracking::Realistic).info();
            for name in LINK_NAMES {
                let p = info.parameters.iter().find(|p| p.name == name).unwrap();
                assert!(p.source.contains("wam7w.conf"), "{name}: {}", p.source);
            }
            assert!(info.parameters.iter().all(|p| !p.source.is_empty()));
            let ideal = task.info();
            assert!(ideal.parameters.iter().all(|p| !p.name.starts_with("link")));
        }
    }
}
