//! The underactuated swing-up of §4.3 (eq. 4.16, 4.17).
//!
//! A pendulum `m l² φ̈ = −μ φ̇ + m g l sin φ + u` with `φ = 0` upright and
//! `φ = π` hanging, driven by one primitive (9 shape kernels and a goal) whose
//! desired angle a joint controller tracks. The controller is computed torque
//! (`m l² φ̈_d + μ φ̇ − m g l sin φ` plus PD on the tracking error) through a
//! smooth saturation `u = (2 u_max/π) atan(π u_raw / (2 u_max))`, so `|u| < u_max`
//! always and the torque term of eq. 4.17 stays finite:
//! `log cos(π u / (2 u_max)) = −½ log(1 + (π u_raw / (2 u_max))²)`.
//!
//! Constants, all in [`SWING_UP`]:
//! - `m = 0.5 kg`, `l = 0.6 m`, `g = 9.81 m/s²`: Fig. 4.7.
//! - `u_max = 1.5 N·m`, about half of `m g l = 2.94 N·m`: the pendulum cannot
//!   even be held horizontal, so it must first swing away from the target to
//!   gather energy (the thesis uses "the same torque limits as Atkeson 1994"
//!   without giving them).
//! - `μ = 0.05 N·m·s/rad`: light viscous friction (our choice).
//! - Controller bandwidth 15 rad/s (our choice; critically damped PD).
//! - Reward eq. 4.17 with `α = −1`, `β = 0.1` (our choice; the thesis gives
//!   the form only; `β > 0` because `log cos(·) ≤ 0`, so both terms are costs), integrated over time (`rₜ` times `Δt`) so the return does
//!   not depend on the control rate; the return `R` is made positive as `exp(R)`.
//! - `T = 4 s`; success: within 10° of upright and slower than 0.5 rad/s at the end.

use firmware_core::DesiredState;
use rand_chacha::ChaCha8Rng;

use crate::demo::{Channel, Demonstration};
use crate::synthetic::{minimum_jerk_profile, sample_times};
use crate::task::TaskId;
use crate::task::{
    plant_in_place, Outcome, Plant, RewardTransform, Task, TaskInfo, TaskLayout, TaskParameter,
};

/// The constants of the swing-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingUpConstants {
    /// Mass, kg.
    pub mass: f64,
    /// Length, m.
    pub length: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Viscous friction, N·m·s/rad.
    pub friction: f64,
    /// Torque limit, N·m.
    pub max_torque: f64,
    /// Controller bandwidth, rad/s.
    pub bandwidth: f64,
    /// Weight of the angle term of eq. 4.17 (negative, as `(φ/π)² ≥ 0`: a cost).
    pub alpha: f64,
    /// Weight of the torque term of eq. 4.17 (positive, as `log cos ≤ 0`: a cost).
    pub beta: f64,
    /// Duration, s.
    pub duration: f64,
    /// Shape kernels of the primitive.
    pub kernels: u16,
}

/// The swing-up as this project runs it.
pub const SWING_UP: SwingUpConstants = SwingUpConstants {
    mass: 0.5,
    length: 0.6,
    gravity: 9.81,
    friction: 0.05,
    max_torque: 1.5,
    bandwidth: 15.0,
    alpha: -1.0,
    beta: 0.1,
    duration: 4.0,
    kernels: 9,
};

/// The pendulum itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pendulum {
    /// Angle from upright, rad, not wrapped.
    pub angle: f64,
    /// Angular velocity, rad/s.
    pub velocity: f64,
    constants: SwingUpConstants,
}

impl Pendulum {
    /// Hanging at rest.
    pub fn hanging(constants: SwingUpConstants) -> Self {
        Self {
            angle: core::f64::consts::PI,
            velocity: 0.0,
            constants,
        }
    }

    /// The angle wrapped to `[−π, π]`.
    pub fn wrapped_angle(&self) -> f64 {
        let two_pi = 2.0 * core::f64::consts::PI;
        let a = (self.angle + core::f64::consts::PI).rem_euclid(two_pi) - core::f64::consts::PI;
        if a < -core::f64::consts::PI {
            a + two_pi
        } else {
            a
        }
    }

    /// The motor's torque for a raw demand: smoothly saturated below `u_max`.
    pub fn saturate(&self, raw: f64) -> f64 {
        let u_max = self.constants.max_torque;
        2.0 * u_max / core::f64::consts::PI
            * libm::atan(core::f64::consts::PI * raw / (2.0 * u_max))
    }

    /// One semi-implicit Euler step under torque `u` (already within the limit).
    pub fn step(&mut self, u: f64, dt: f64) {
        let c = &self.constants;
        let inertia = c.mass * c.length * c.length;
        let acceleration = (-c.friction * self.velocity
            + c.mass * c.gravity * c.length * libm::sin(self.angle)
            + u)
            / inertia;
        self.velocity += dt * acceleration;
        self.angle += dt * self.velocity;
    }
}

/// The swing-up task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingUp {
    constants: SwingUpConstants,
}

impl SwingUp {
    /// The task with [`SWING_UP`].
    pub const fn new() -> Self {
        Self {
            constants: SWING_UP,
        }
    }

    /// The task with other constants (e.g. no torque limit, for comparison).
    pub const fn with_constants(constants: SwingUpConstants) -> Self {
        Self { constants }
    }

    /// Its constants.
    pub const fn constants(&self) -> &SwingUpConstants {
        &self.constants
    }
}

impl Default for SwingUp {
    fn default() -> Self {
        Self::new()
    }
}

impl Task for SwingUp {
    fn layout(&self) -> TaskLayout {
        TaskLayout {
            id: TaskId::SwingUp,
            dofs: 1,
            ext_dims: 0,
            duration: self.constants.duration,
            kernels: self.constants.kernels,
            reward_transform: RewardTransform::ExpOfReturn,
        }
    }

    fn info(&self) -> TaskInfo {
        let c = &self.constants;
        let p = |name, value: String, source| TaskParameter {
            name,
            value,
            source,
        };
        TaskInfo::new(
            self.layout(),
            "underactuated pendulum swing-up under a torque limit, one joint primitive",
            "§4.3",
            vec!["phi".into()],
            vec![
                p("m", format!("{} kg", c.mass), "Fig. 4.7"),
                p("l", format!("{} m", c.length), "Fig. 4.7"),
                p("g", format!("{} m/s^2", c.gravity), "Fig. 4.7"),
                p(
                    "mu",
                    format!("{} N m s/rad", c.friction),
                    "our choice (viscous friction)",
                ),
                p(
                    "u_max",
                    format!("{} N m", c.max_torque),
                    "our choice: half of m g l, so no direct swing-up",
                ),
                p(
                    "controller",
                    format!(
                        "computed torque, PD at {} rad/s, smooth saturation",
                        c.bandwidth
                    ),
                    "our choice",
                ),
                p(
                    "alpha",
                    format!("{}", c.alpha),
                    "eq. 4.17 form; value our choice",
                ),
                p(
                    "beta",
                    format!("{}", c.beta),
                    "eq. 4.17 form; value our choice",
                ),
                p("T", format!("{} s", c.duration), "our choice"),
                p("kernels", format!("{} + goal", c.kernels), "§4.3"),
            ],
        )
    }

    fn plant(&self, _rng: &mut ChaCha8Rng, _perturbation_scale: f64) -> Box<dyn Plant> {
        Box::new(self.hanging())
    }

    fn plant_in<'s>(
        &self,
        _rng: &mut ChaCha8Rng,
        _perturbation_scale: f64,
        slot: &'s mut Option<Box<dyn Plant>>,
    ) -> &'s mut dyn Plant {
        plant_in_place(slot, self.hanging())
    }
}

impl SwingUp {
    fn hanging(&self) -> SwingUpPlant {
        SwingUpPlant {
            pendulum: Pendulum::hanging(self.constants),
            torque: 0.0,
        }
    }
}

struct SwingUpPlant {
    pendulum: Pendulum,
    torque: f64,
}

impl Plant for SwingUpPlant {
    fn begin(&mut self, _start: &[DesiredState]) {}

    fn external(&self) -> Option<crate::task::ExternalState> {
        None
    }

    fn step(&mut self, command: &[DesiredState], dt: f64, _tick: usize) -> f64 {
        let c = self.pendulum.constants;
        let d = command.first().copied().unwrap_or_default();
        let (q, qd) = (self.pendulum.angle, self.pendulum.velocity);
        let inertia = c.mass * c.length * c.length;
        let kp = inertia * c.bandwidth * c.bandwidth;
        let kd = inertia * 2.0 * c.bandwidth;
        let raw = inertia * f64::from(d.acceleration) + c.friction * qd
            - c.mass * c.gravity * c.length * libm::sin(q)
            + kp * (f64::from(d.position) - q)
            + kd * (f64::from(d.velocity) - qd);
        let u = self.pendulum.saturate(raw);
        let x = core::f64::consts::PI * raw / (2.0 * c.max_torque);
        let angle = self.pendulum.wrapped_angle() / core::f64::consts::PI;
        let two_over_pi = 2.0 / core::f64::consts::PI;
        let reward = dt
            * (c.alpha * angle * angle
                + c.beta * two_over_pi * two_over_pi * (-0.5 * libm::log1p(x * x)));
        self.torque = u;
        self.pendulum.step(u, dt);
        reward
    }

    fn outcome(&self) -> Outcome {
        let upright = self.pendulum.wrapped_angle().abs() < 10f64.to_radians()
            && self.pendulum.velocity.abs() < 0.5;
        Outcome {
            success: Some(upright),
            miss_distance: None,
        }
    }

    fn state_columns(&self) -> Vec<String> {
        vec!["phi".into(), "phi.vel".into(), "torque".into()]
    }

    fn state(&self, out: &mut Vec<f64>) {
        out.extend([self.pendulum.angle, self.pendulum.velocity, self.torque]);
    }

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }
}

/// The hand-designed swing standing in for the thesis's kinesthetic teach-in:
/// a back-swing of `0.8 sin⁴(π t / 1.2)` rad away from the target during the
/// first 1.2 s, overlapped by a minimum-jerk swing from hanging (`π`) to
/// upright (`0`) over `0.6 … 2.0 s`, then holding upright until `T`. Tracked
/// without a torque limit it swings up; under `u_max` it does not.
pub fn demonstration_angle(t: f64) -> f64 {
    let pi = core::f64::consts::PI;
    let bump = if t < 1.2 {
        let s = libm::sin(pi * t / 1.2);
        0.8 * s * s * s * s
    } else {
        0.0
    };
    pi + bump - pi * minimum_jerk_profile((t - 0.6) / 1.4)
}

/// The swing-up teach-in ([`demonstration_angle`]) at 500 Hz.
pub fn demonstration() -> Demonstration {
    let time = sample_times(SWING_UP.duration, 500.0);
    let phi = time.iter().map(|&t| demonstration_angle(t)).collect();
    Demonstration {
        time,
        dofs: vec![Channel::new("phi", phi)],
        ext: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pushing_one_way_at_the_limit_never_comes_near_upright() {
        let mut p = Pendulum::hanging(SWING_UP);
        let u = p.saturate(1e9);
        assert!(u < SWING_UP.max_torque && u > 0.999 * SWING_UP.max_torque);
        let mut closest = f64::INFINITY;
        for _ in 0..5000 {
            p.step(u, 0.002);
            closest = closest.min(p.wrapped_angle().abs());
        }
        // Static balance at sin⁻¹(u/mgl) ≈ 31° from hanging; the swing overshoots to
        // about twice that, far from the ±90° that would let gravity help.
        assert!(closest > 1.8, "came within {closest} rad of upright");
    }

    #[test]
    fn wrapping_keeps_angles_in_range() {
        let mut p = Pendulum::hanging(SWING_UP);
        for a in [-7.0, -3.2, 0.0, 3.1, 3.2, 6.4, 12.0] {
            p.angle = a;
            let w = p.wrapped_angle();
            assert!((-core::f64::consts::PI..=core::f64::consts::PI).contains(&w));
            assert!((libm::cos(w) - libm::cos(a)).abs() < 1e-12);
        }
    }
}

#[cfg(test)]
mod reward_tests {
    use super::*;

    #[test]
    fn both_terms_of_the_reward_are_costs() {
        // Upright and without torque is the best a step can do: reward 0.
        let mut plant = SwingUpPlant {
            pendulum: Pendulum::hanging(SWING_UP),
            torque: 0.0,
        };
        plant.pendulum.angle = 0.0;
        let hold = DesiredState::default();
        let r = plant.step(&[hold], 0.002, 0);
        assert!(r.abs() < 1e-12, "{r}");
        // Any torque costs, any angle costs.
        let mut plant = SwingUpPlant {
            pendulum: Pendulum::hanging(SWING_UP),
            torque: 0.0,
        };
        plant.pendulum.angle = 0.0;
        let push = DesiredState {
            position: 0.3,
            velocity: 0.0,
            acceleration: 0.0,
        };
        assert!(plant.step(&[push], 0.002, 0) < 0.0);
        let mut plant = SwingUpPlant {
            pendulum: Pendulum::hanging(SWING_UP),
            torque: 0.0,
        };
        let hanging = DesiredState {
            position: core::f32::consts::PI,
            velocity: 0.0,
            acceleration: 0.0,
        };
        assert!(plant.step(&[hanging], 0.002, 0) < 0.0);
    }
}
