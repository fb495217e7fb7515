//! Ball, string and cup (§4.1.2), in 3-D at 500 Hz.
//!
//! - The string is a spring-damper on the squared distance `l = |d|²`,
//!   `d = b − o` from its anchor `o` (the cup's bottom center) to the ball
//!   (eq. 4.2–4.7), enforced by Gauss's principle when taut (`|d| ≥ l₀`): the
//!   constraint acceleration is `d (β − dᵀg) / |d|²` with
//!   `β = −|ḋ|² + dᵀö − D dᵀḋ − (K/2)(|d|² − l₀²)` (eq. 4.9–4.11 in 3-D). A
//!   string cannot push: a constraint that would push the ball away is dropped.
//! - When slack the ball flies freely under gravity.
//! - The cup is an upright thin-walled cylinder in its own frame (z along its
//!   axis, bottom at z = 0, rim at z = `height`). Contacts with the inner and
//!   outer wall, the bottom (both faces) and the rim edge reflect the ball's
//!   velocity relative to the cup's material along the contact normal by
//!   `ϑ = 1.5` (eq. 4.12: `ϑ = 2` would be a perfect reflection) and move the
//!   ball back onto the contact surface, so no step ends inside a wall.
//! - Semi-implicit Euler (eq. 4.13).

/// How far inside its nominal length the string already takes load. Without
/// this band, the stabilised constraint overshoots into the slack side on
/// every radial oscillation and the hanging ball bounces on its string,
/// losing energy to the switching; with it, a swinging ball stays on the
/// string as long as the string can pull, and goes slack only when holding it
/// would take a push.
pub const STRING_ENGAGEMENT: f64 = 0.001;

/// Approach speeds below this (m/s) end in resting contact rather than a
/// bounce; it is a few times the speed gravity adds in one 2 ms step.
pub const RESTING_SPEED: f64 = 0.05;

/// 3-vector arithmetic on arrays.
pub type Vec3 = [f64; 3];

pub(crate) fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(crate) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(crate) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A rotation as a row-major matrix.
pub type Mat3 = [[f64; 3]; 3];

/// The identity rotation.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

pub(crate) fn mul(m: &Mat3, v: Vec3) -> Vec3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}
pub(crate) fn mul_transposed(m: &Mat3, v: Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// The physical constants of the toy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallCupConstants {
    /// String length `l₀`, m (§4.4: 40 cm).
    pub string_length: f64,
    /// String stiffness `K` on the squared length, 1/s².
    pub stiffness: f64,
    /// String damping `D`, 1/s.
    pub damping: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Ball radius, m.
    pub ball_radius: f64,
    /// Cup inner radius, m.
    pub cup_radius: f64,
    /// Cup depth from bottom to rim, m.
    pub cup_height: f64,
    /// Reflection factor `ϑ` of eq. 4.12.
    pub reflection: f64,
}

/// The toy as simulated: a 40 cm string (§4.4), `ϑ = 1.5` (§4.1.2); the cup
/// and ball sizes are those of a common wooden toy (our choice: 7 cm inner
/// diameter, 8 cm deep, 3 cm ball); `K = 10⁴ s⁻²`, `D = 100 s⁻¹` make the
/// string settle within a few ticks without ringing at 500 Hz (the thesis
/// tuned its coefficients to motion capture and does not give them).
pub const TOY: BallCupConstants = BallCupConstants {
    string_length: 0.4,
    stiffness: 1.0e4,
    damping: 100.0,
    gravity: 9.81,
    ball_radius: 0.015,
    cup_radius: 0.035,
    cup_height: 0.08,
    reflection: 1.5,
};

/// The cup's pose and motion at one tick, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CupMotion {
    /// Position of the cup frame's origin (bottom center, the string's anchor).
    pub position: Vec3,
    /// Its velocity.
    pub velocity: Vec3,
    /// Its acceleration.
    pub acceleration: Vec3,
    /// Orientation: columns are the cup frame's axes in world coordinates.
    pub rotation: Mat3,
    /// Angular velocity in world coordinates.
    pub angular_velocity: Vec3,
}

impl CupMotion {
    /// An upright cup at `position` moving with `velocity` and `acceleration`.
    pub fn upright(position: Vec3, velocity: Vec3, acceleration: Vec3) -> Self {
        Self {
            position,
            velocity,
            acceleration,
            rotation: IDENTITY,
            angular_velocity: [0.0; 3],
        }
    }

    /// A world point expressed in the cup frame.
    pub fn to_local(&self, world: Vec3) -> Vec3 {
        mul_transposed(&self.rotation, sub(world, self.position))
    }

    /// Velocity of the cup's material at world point `world`.
    pub fn material_velocity(&self, world: Vec3) -> Vec3 {
        add(
            self.velocity,
            cross(self.angular_velocity, sub(world, self.position)),
        )
    }
}

/// What happened to the ball in one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepEvents {
    /// The ball's center crossed the rim plane downwards in this step; its
    /// offset from the cup axis in the rim plane (cup frame x, y).
    pub crossed_rim_downwards: Option<[f64; 2]>,
    /// The string was taut.
    pub taut: bool,
    /// A contact with the cup was resolved.
    pub contact: bool,
    /// The acceleration the string gave the ball in this step (zero when
    /// slack): times the ball's mass, minus, it is the string's pull on the
    /// cup, which a plant with arm dynamics applies to the arm.
    pub string_acceleration: Vec3,
}

/// The ball's state in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ball {
    /// Position, m.
    pub position: Vec3,
    /// Velocity, m/s.
    pub velocity: Vec3,
}

impl Ball {
    /// Whether the ball's center is inside the cup (within its wall, above its bottom, below its rim).
    pub fn is_inside(&self, cup: &CupMotion, c: &BallCupConstants) -> bool {
        let l = cup.to_local(self.position);
        libm::hypot(l[0], l[1]) < c.cup_radius && l[2] > 0.0 && l[2] < c.cup_height
    }

    /// Advances the ball by one step of `dt` with the cup moving as `cup`
    /// (the cup at the end of the step) and resolves contacts.
    pub fn step(&mut self, cup: &CupMotion, c: &BallCupConstants, dt: f64) -> StepEvents {
        let mut events = StepEvents::default();
        let before = cup.to_local(self.position);
        let g = [0.0, 0.0, -c.gravity];
        let d = sub(self.position, cup.position);
        let dd = sub(self.velocity, cup.velocity);
        let length2 = dot(d, d);
        let mut acceleration = g;
        let engaged = c.string_length - STRING_ENGAGEMENT;
        if length2 >= engaged * engaged {
            let beta = -dot(dd, dd) + dot(d, cup.acceleration)
                - c.damping * dot(d, dd)
                - 0.5 * c.stiffness * (length2 - c.string_length * c.string_length);
            let constraint = scale(d, (beta - dot(d, g)) / length2);
            // The string pulls (constraint against d) but never pushes.
            if dot(constraint, d) < 0.0 {
                acceleration = add(g, constraint);
                events.taut = true;
                events.string_acceleration = constraint;
            }
        }
        self.velocity = add(self.velocity, scale(acceleration, dt));
        self.position = add(self.position, scale(self.velocity, dt));
        let (contact, local) = self.resolve_contacts(cup, c, before);
        events.contact = contact;
        // Without a contact the ball has not moved since `local` was taken.
        let after = if contact {
            cup.to_local(self.position)
        } else {
            local
        };
        if before[2] > c.cup_height && after[2] <= c.cup_height {
            events.crossed_rim_downwards = Some([after[0], after[1]]);
        }
        events
    }

    /// Pushes the ball out of any wall it entered and reflects its relative
    /// velocity; `before` is its previous position in the cup frame, which
    /// tells which side of the thin wall it is on. Returns whether there was
    /// a contact, and the ball's position in the cup frame before it was
    /// resolved.
    fn resolve_contacts(
        &mut self,
        cup: &CupMotion,
        c: &BallCupConstants,
        before: Vec3,
    ) -> (bool, Vec3) {
        let local = cup.to_local(self.position);
        if clear_of_the_cup(before, local, c) {
            return (false, local);
        }
        (self.resolve_contacts_near(cup, c, before, local), local)
    }

    /// [`Ball::resolve_contacts`] for a ball at `local` in the cup frame
    /// that may be near it.
    fn resolve_contacts_near(
        &mut self,
        cup: &CupMotion,
        c: &BallCupConstants,
        before: Vec3,
        mut local: Vec3,
    ) -> bool {
        let r = c.ball_radius;
        let (radius, height) = (c.cup_radius, c.cup_height);
        let rho = libm::hypot(local[0], local[1]);
        let radial = if rho > 1e-12 {
            [local[0] / rho, local[1] / rho, 0.0]
        } else {
            [1.0, 0.0, 0.0]
        };
        let before_rho = libm::hypot(before[0], before[1]);
        // Which side of the thin wall the ball was on: inside the cup's
        // cylinder above its bottom, beside it, or below its bottom.
        let was_inside = before_rho < radius && before[2] >= 0.0;
        let was_beside = before_rho >= radius;
        let mut normal: Option<(Vec3, Vec3)> = None; // (normal, corrected local position)
        if was_inside {
            if local[2] < height && rho > radius - r {
                local = add(scale(radial, radius - r), [0.0, 0.0, local[2]]);
                normal = Some((scale(radial, -1.0), local));
            }
            if local[2] < r {
                local[2] = r;
                normal = Some(([0.0, 0.0, 1.0], local));
            }
        } else if was_beside {
            if local[2] >= 0.0 && local[2] < height && rho < radius + r {
                local = add(scale(radial, radius + r), [0.0, 0.0, local[2]]);
                normal = Some((radial, local));
            }
        } else if local[2] > -r && rho < radius {
            local[2] = -r;
            normal = Some(([0.0, 0.0, -1.0], local));
        }
        if normal.is_none() {
            // The edges: circles of radius `radius` at the rim and at the bottom.
            for edge in [height, 0.0] {
                let (dr, dz) = (rho - radius, local[2] - edge);
                let distance = libm::hypot(dr, dz);
                if distance < r && distance > 1e-12 {
                    let n = add(scale(radial, dr / distance), [0.0, 0.0, dz / distance]);
                    let corrected =
                        add([radial[0] * radius, radial[1] * radius, edge], scale(n, r));
                    normal = Some((n, corrected));
                    break;
                }
            }
        }
        let Some((n_local, corrected)) = normal else {
            return false;
        };
        let n = mul(&cup.rotation, n_local);
        self.position = add(mul(&cup.rotation, corrected), cup.position);
        let relative = sub(self.velocity, cup.material_velocity(self.position));
        let approach = dot(relative, n);
        if approach < -RESTING_SPEED {
            // eq. 4.12: an acceleration ϑ (ḃ − ċ)/Δt along the normal over one step.
            self.velocity = sub(self.velocity, scale(n, c.reflection * approach));
        } else if approach < 0.0 {
            // A resting contact: the reflection law alone would chatter forever.
            self.velocity = sub(self.velocity, scale(n, approach));
        }
        true
    }
}

/// Whether the ball, at its local positions `before` and `now`, is so far
/// from the cup (more than a ball diameter) that the full contact test
/// (`Ball::resolve_contacts_near`) cannot find a contact, decided without its square roots: most steps of a
/// swing are spent far from the cup, and the roots were half of a step.
/// Each case is one where every branch of the full test is known to find
/// nothing, with a margin of a ball radius over the few ulps its roots and
/// these squares differ by, so skipping it changes no bit of a rollout:
/// - below the bottom then and now: not inside; beside needs `z ≥ 0` and
///   below needs `z > −r`; both edges are more than `2r` away in `z`;
/// - above the rim now and not below the bottom before: inside needs
///   `z < height`, beside too, below needs `z < 0` before; both edges are
///   more than `2r` away in `z`;
/// - outside the cylinder of radius `R + 2r` then and now: beside, with
///   `ρ ≥ R + r`; both edges are more than `r` away in `ρ`.
fn clear_of_the_cup(before: Vec3, now: Vec3, c: &BallCupConstants) -> bool {
    let (r, radius, height) = (c.ball_radius, c.cup_radius, c.cup_height);
    if !(r > 0.0 && radius >= 0.0 && height >= 0.0) {
        return false;
    }
    let margin = 2.0 * r;
    // Cheapest first: hanging below the cup is most of a swing.
    if before[2] < -margin && now[2] < -margin {
        return true;
    }
    if before[2] >= 0.0 && now[2] > height + margin {
        return true;
    }
    let far = (radius + margin) * (radius + margin);
    let rho2 = |p: Vec3| p[0] * p[0] + p[1] * p[1];
    rho2(now) > far && rho2(before) > far
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.002;

    fn still_cup() -> CupMotion {
        CupMotion::upright([0.0; 3], [0.0; 3], [0.0; 3])
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(20_000))]

        /// Wherever the shortcut skips the contact test, the full test finds
        /// nothing and changes nothing.
        #[test]
        fn a_ball_clear_of_the_cup_has_no_contact(
            before in proptest::array::uniform3(-0.12f64..0.18),
            now in proptest::array::uniform3(-0.12f64..0.18),
            velocity in proptest::array::uniform3(-3.0f64..3.0),
        ) {
            let cup = still_cup();
            if clear_of_the_cup(before, now, &TOY) {
                let mut ball = Ball { position: now, velocity };
                proptest::prop_assert!(!ball.resolve_contacts_near(&cup, &TOY, before, now));
                proptest::prop_assert_eq!(ball.position, now);
                proptest::prop_assert_eq!(ball.velocity, velocity);
            }
        }
    }

    #[test]
    fn the_contact_shortcut_keeps_the_cases_near_the_cup() {
        let (r, radius, height) = (TOY.ball_radius, TOY.cup_radius, TOY.cup_height);
        // Just outside every margin: clear; just inside: the full test runs.
        let clear = |before: Vec3, now: Vec3| clear_of_the_cup(before, now, &TOY);
        assert!(clear([0.0, 0.0, -2.01 * r], [0.0, 0.0, -2.01 * r]));
        assert!(!clear([0.0, 0.0, -1.99 * r], [0.0, 0.0, -2.01 * r]));
        assert!(clear([0.0, 0.0, 0.0], [0.0, 0.0, height + 2.01 * r]));
        assert!(!clear([0.0, 0.0, -0.001], [0.0, 0.0, height + 2.01 * r]));
        let side = radius + 2.01 * r;
        assert!(clear([side, 0.0, 0.05], [0.0, side, 0.05]));
        assert!(!clear([side, 0.0, 0.05], [radius + 1.99 * r, 0.0, 0.05]));
        let mut odd = TOY;
        odd.ball_radius = 0.0;
        assert!(!clear_of_the_cup([1.0; 3], [1.0; 3], &odd));
    }

    #[test]
    fn free_flight_is_the_exact_discrete_parabola() {
        // Inside the string's reach and away from the cup: no force but gravity.
        let mut ball = Ball {
            position: [0.15, 0.0, 0.1],
            velocity: [0.2, 0.1, 1.0],
        };
        let (p0, v0) = (ball.position, ball.velocity);
        for i in 1..=150 {
            let events = ball.step(&still_cup(), &TOY, DT);
            assert!(!events.taut && !events.contact);
            let t = i as f64 * DT;
            // Semi-implicit Euler under constant g is the parabola of the
            // continuous flight advanced by half a step's gravity drift.
            let z = p0[2] + v0[2] * t - 0.5 * TOY.gravity * t * (t + DT);
            assert!((ball.position[2] - z).abs() < 1e-12, "z at {i}");
            assert!((ball.position[0] - (p0[0] + v0[0] * t)).abs() < 1e-12);
            assert!((ball.position[1] - (p0[1] + v0[1] * t)).abs() < 1e-12);
        }
    }

    #[test]
    fn a_taut_undamped_string_pendulum_keeps_its_energy() {
        let c = BallCupConstants {
            damping: 0.0,
            ..TOY
        };
        let angle: f64 = 0.5;
        let l = c.string_length;
        let mut ball = Ball {
            position: [l * angle.sin(), 0.0, -l * angle.cos()],
            velocity: [0.0; 3],
        };
        let energy = |b: &Ball| 0.5 * dot(b.velocity, b.velocity) + c.gravity * b.position[2];
        let e0 = energy(&ball);
        let mut worst = 0.0f64;
        for _ in 0..5000 {
            ball.step(&still_cup(), &c, DT);
            worst = worst.max((energy(&ball) - e0).abs());
        }
        // Documented bound: 1 % of m g l₀ over 10 s.
        assert!(worst < 0.01 * c.gravity * l, "energy drift {worst}");
    }

    #[test]
    fn a_dropped_ball_comes_to_rest_inside_the_cup() {
        let mut ball = Ball {
            position: [0.005, -0.004, 0.3],
            velocity: [0.0; 3],
        };
        let cup = still_cup();
        let mut crossed = None;
        for _ in 0..2000 {
            let e = ball.step(&cup, &TOY, DT);
            crossed = crossed.or(e.crossed_rim_downwards);
        }
        assert!(ball.is_inside(&cup, &TOY));
        assert!(dot(ball.velocity, ball.velocity).sqrt() < 1e-3);
        assert!((ball.position[2] - TOY.ball_radius).abs() < 1e-3);
        let [x, y] = crossed.unwrap();
        assert!((x - 0.005).abs() < 1e-9 && (y + 0.004).abs() < 1e-9);
    }

    #[test]
    fn no_step_ends_inside_a_wall() {
        // Balls thrown at the cup from many directions and speeds.
        let cup = still_cup();
        let c = TOY;
        let mut contacts = 0;
        for i in 0..400 {
            let a = i as f64 * 0.618_034 * std::f64::consts::TAU;
            let speed = 0.5 + (i % 7) as f64 * 0.6;
            let height = (i % 11) as f64 * 0.012 - 0.02;
            let mut ball = Ball {
                position: [0.2 * a.cos(), 0.2 * a.sin(), height + 0.05],
                velocity: [
                    -speed * a.cos(),
                    -speed * a.sin(),
                    0.5 * ((i % 5) as f64 - 2.0),
                ],
            };
            for _ in 0..300 {
                contacts += ball.step(&cup, &c, DT).contact as usize;
                let l = cup.to_local(ball.position);
                let rho = (l[0] * l[0] + l[1] * l[1]).sqrt();
                let in_wall = (rho - c.cup_radius).abs() < c.ball_radius - 1e-9
                    && l[2] > 0.0
                    && l[2] < c.cup_height;
                let in_bottom = rho < c.cup_radius && l[2].abs() < c.ball_radius - 1e-9;
                assert!(!in_wall && !in_bottom, "throw {i}: ball at {l:?}");
            }
        }
        assert!(
            contacts > 100,
            "the throws must actually hit the cup ({contacts})"
        );
    }
}
