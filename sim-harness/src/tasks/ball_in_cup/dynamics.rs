//! Rigid-body dynamics of the 7-DOF Barrett WAM: inverse dynamics by the
//! recursive Newton–Euler algorithm, the joint-space mass matrix by the
//! composite-rigid-body algorithm, and forward dynamics by Featherstone's
//! articulated-body algorithm (O(n), what the plant runs at 1 kHz) with the
//! mass matrix's Cholesky factor as its independent check.
//!
//! The kinematics are Barrett's standard Denavit–Hartenberg table and the
//! inertial parameters Barrett's inertial specification of September 2008,
//! as libbarrett's `wam7w.conf` publishes them: each link's mass, centre of
//! mass and inertia tensor about the centre of mass, in that link's DH frame
//! (frame `i` sits at the far end of link `i`; joint `i` turns about the z
//! axis of frame `i − 1`). The tool plate adds `α = +π/2` without moving
//! the origin, so the tool frame's origin is link 7's. Gravity is −9.81 m/s²
//! along the base z axis. Motor friction and rotor inertia are not modelled
//! (the published figures do not give them).
//!
//! Everything uses fixed-size `nalgebra` types, so a step allocates nothing:
//! the plant runs this at 1 kHz inside every rollout. The Newton–Euler
//! recursions work in link frames; the articulated-body algorithm works in
//! spatial vectors about the base origin in base axes, where every link's
//! joint axis and inertia are read off the chain's frames and the
//! articulated inertias pass from child to parent by a plain sum (no
//! spatial transforms between links), which costs the fewest operations for
//! a chain this short.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Degrees of freedom.
pub const DOFS: usize = 7;
/// Joint-space vectors.
pub type JointVector = SVector<f64, DOFS>;
/// Joint-space matrices.
pub type JointMatrix = SMatrix<f64, DOFS, DOFS>;

/// Gravity, m/s², along −z of the base frame.
pub const GRAVITY: f64 = 9.81;

const HALF_PI: f64 = core::f64::consts::FRAC_PI_2;

/// One link: its DH row and its inertial parameters in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// DH `a`, m.
    pub a: f64,
    /// DH `α`, rad.
    pub alpha: f64,
    /// DH `d`, m.
    pub d: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub com: [f64; 3],
    /// Inertia about the centre of mass in the link frame's axes:
    /// `Ixx, Iyy, Izz, Ixy, Ixz, Iyz`, kg·m².
    pub inertia: [f64; 6],
}

/// The WAM's links, base to tip (libbarrett `wam7w.conf`).
pub const WAM_LINKS: [Link; DOFS] = [
    Link {
        a: 0.0,
        alpha: -HALF_PI,
        d: 0.0,
        mass: 10.7677,
        com: [-0.00443, 0.12189, -0.00066],
        inertia: [
            0.134_880_33,
            0.113_283_69,
            0.090_463_30,
            -0.002_130_41,
            -0.000_124_85,
            0.000_685_55,
        ],
    },
    Link {
        a: 0.0,
        alpha: HALF_PI,
        d: 0.0,
        mass: 3.8749,
        com: [-0.00237, 0.03106, 0.01542],
        inertia: [
            0.021_409_58,
            0.013_778_75,
            0.015_589_06,
            0.000_271_72,
            0.000_024_61,
            -0.001_819_20,
        ],
    },
    Link {
        a: 0.045,
        alpha: -HALF_PI,
        d: 0.55,
        mass: 1.8023,
        com: [-0.03826, 0.20751, 0.00003],
        inertia: [
            0.059_110_77,
            0.003_245_50,
            0.059_270_43,
            -0.002_496_12,
            0.000_007_38,
            -0.000_017_67,
        ],
    },
    Link {
        a: -0.045,
        alpha: HALF_PI,
        d: 0.0,
        mass: 2.172_662_12,
        com: [0.005_534_08, 0.000_068_22, 0.119_276_95],
        inertia: [
            0.010_674_91,
            0.010_586_59,
            0.002_820_36,
            0.000_045_03,
            -0.001_355_57,
            -0.000_110_02,
        ],
    },
    Link {
        a: 0.0,
        alpha: -HALF_PI,
        d: 0.3,
        mass: 0.356_556_92,
        com: [0.000_054_83, 0.028_862_86, 0.001_484_93],
        inertia: [
            0.000_371_12,
            0.000_194_34,
            0.000_382_09,
            -0.000_000_08,
            -0.000_000_03,
            -0.000_016_13,
        ],
    },
    Link {
        a: 0.0,
        alpha: HALF_PI,
        d: 0.0,
        mass: 0.409_158_86,
        com: [-0.000_059_23, -0.016_861_23, 0.024_190_52],
        inertia: [
            0.000_548_89,
            0.000_238_46,
            0.000_451_33,
            0.000_000_19,
            -0.000_000_10,
            -0.000_044_30,
        ],
    },
    Link {
        a: 0.0,
        alpha: -HALF_PI,
        d: 0.0609,
        mass: 0.075_482_70,
        com: [0.000_148_36, 0.000_072_52, -0.003_351_85],
        inertia: [
            0.000_039_11,
            0.000_038_77,
            0.000_076_14,
            0.000_000_19,
            0.0,
            0.0,
        ],
    },
];

/// A link's inertial parameters as used by the recursions.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Body {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

/// The tool frame's pose and motion in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolMotion {
    /// Origin, m.
    pub position: Vector3<f64>,
    /// Its velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Its acceleration, m/s².
    pub acceleration: Vector3<f64>,
    /// Orientation: the columns are the tool frame's axes.
    pub rotation: Matrix3<f64>,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Angular acceleration, rad/s².
    pub angular_acceleration: Vector3<f64>,
}

/// The arm's model: its links with an optional point payload on the tool.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    links: [Link; DOFS],
    bodies: [Body; DOFS],
    /// `(sin α, cos α)` per link: constants, computed once.
    alpha_trig: [(f64, f64); DOFS],
}

/// What the environment does to the tool: a force and a moment about the
/// tool frame's origin, both in the base frame (N, N·m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TipLoad {
    /// Force on the tool.
    pub force: Vector3<f64>,
    /// Moment on the tool about its origin.
    pub moment: Vector3<f64>,
}

impl Arm {
    /// The bare WAM of [`WAM_LINKS`].
    pub fn wam() -> Self {
        Self::new(WAM_LINKS)
    }

    /// An arm of these links.
    pub fn new(links: [Link; DOFS]) -> Self {
        let bodies = links.map(|l| {
            let [xx, yy, zz, xy, xz, yz] = l.inertia;
            Body {
                mass: l.mass,
                com: Vector3::from(l.com),
                inertia: Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
            }
        });
        let alpha_trig = links.map(|l| (libm::sin(l.alpha), libm::cos(l.alpha)));
        Self {
            links,
            bodies,
            alpha_trig,
        }
    }

    /// This arm with a point mass of `mass` kg fixed at `at` (m, link 7's
    /// frame, which shares its origin with the tool frame) merged into
    /// link 7: mass, centre of mass and, by the parallel-axis theorem,
    /// inertia about the new centre of mass.
    pub fn with_payload(mut self, mass: f64, at: [f64; 3]) -> Self {
        if let Some(b) = self.bodies.last_mut() {
            let at = Vector3::from(at);
            let total = b.mass + mass;
            if total > 0.0 {
                let com = (b.com * b.mass + at * mass) / total;
                let shift = |m: f64, r: Vector3<f64>| {
                    (Matrix3::identity() * r.dot(&r) - r * r.transpose()) * m
                };
                b.inertia = b.inertia + shift(b.mass, b.com - com) + shift(mass, at - com);
                b.com = com;
                b.mass = total;
            }
        }
        self
    }

    /// The links.
    pub fn links(&self) -> &[Link; DOFS] {
        &self.links
    }

    /// Every frame of the chain at `q`: what all the algorithms below
    /// share, computed once per posture (the trigonometry is most of a
    /// pass's cost).
    pub fn frames(&self, q: &JointVector) -> Frames {
        let mut f = Frames {
            local: [Matrix3::identity(); DOFS],
            offset: [Vector3::zeros(); DOFS],
            rot: [Matrix3::identity(); DOFS + 1],
            origin: [Vector3::zeros(); DOFS + 1],
        };
        for i in 0..DOFS {
            let (sa, ca) = self.alpha_trig[i];
            let (a, d) = (self.links[i].a, self.links[i].d);
            // One argument reduction for both: the same bits as `sin`, `cos`.
            let (st, ct) = libm::sincos(q[i]);
            // R_i^{i−1} and the origin of frame i seen from frame i − 1's, in frame i.
            let r = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
            let p = Vector3::new(a, d * sa, d * ca);
            f.local[i] = r;
            f.offset[i] = p;
            f.rot[i + 1] = f.rot[i] * r;
            f.origin[i + 1] = f.origin[i] + f.rot[i + 1] * p;
        }
        f
    }

    /// Joint torques that give the accelerations `qdd` at `q, qd` under
    /// gravity scaled by `gravity` (1 for the real arm, 0 for none) with
    /// `tip` acting on the tool: the recursive Newton–Euler algorithm.
    pub fn inverse_dynamics(
        &self,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> JointVector {
        self.inverse_dynamics_in(&self.frames(q), qd, qdd, gravity, tip)
    }

    /// [`Arm::inverse_dynamics`] at the posture of `frames`.
    pub fn inverse_dynamics_in(
        &self,
        frames: &Frames,
        qd: &JointVector,
        qdd: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> JointVector {
        let z = Vector3::z();
        let mut w = [Vector3::zeros(); DOFS];
        let mut wd = [Vector3::zeros(); DOFS];
        let mut acc_com = [Vector3::zeros(); DOFS];
        // The base accelerates upwards instead of gravity pulling down.
        let (mut w_prev, mut wd_prev) = (Vector3::zeros(), Vector3::zeros());
        let mut a_prev = Vector3::new(0.0, 0.0, GRAVITY * gravity);
        for i in 0..DOFS {
            let (r, p) = (&frames.local[i], &frames.offset[i]);
            let rt = r.transpose();
            let wi = rt * (w_prev + z * qd[i]);
            let wdi = rt * (wd_prev + z * qdd[i] + w_prev.cross(&(z * qd[i])));
            let ai = rt * a_prev + wdi.cross(p) + wi.cross(&wi.cross(p));
            let c = self.bodies[i].com;
            acc_com[i] = ai + wdi.cross(&c) + wi.cross(&wi.cross(&c));
            (w[i], wd[i]) = (wi, wdi);
            (w_prev, wd_prev, a_prev) = (wi, wdi, ai);
        }
        let to_tip = frames.rot[DOFS].transpose();
        // What link 7 exerts on the environment, in its frame.
        let mut f_next = -(to_tip * tip.force);
        let mut n_next = -(to_tip * tip.moment);
        let mut tau = JointVector::zeros();
        for i in (0..DOFS).rev() {
            let b = &self.bodies[i];
            // f_next, n_next are in frame i: the tip's above, the outer
            // link's rotated in from frame i + 1 below.
            let f = f_next + acc_com[i] * b.mass;
            let n = n_next - b.com.cross(&f_next)
                + (frames.offset[i] + b.com).cross(&f)
                + b.inertia * wd[i]
                + w[i].cross(&(b.inertia * w[i]));
            // Joint i turns about frame i − 1's z axis: row 2 of R_i^{i−1}.
            let r = &frames.local[i];
            tau[i] = n.dot(&Vector3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]));
            f_next = r * f;
            n_next = r * n;
        }
        tau
    }

    /// The joint-space mass matrix `M(q)` by the composite-rigid-body
    /// algorithm: symmetric and positive definite.
    pub fn mass_matrix(&self, q: &JointVector) -> JointMatrix {
        self.mass_matrix_in(&self.frames(q))
    }

    /// [`Arm::mass_matrix`] at the posture of `frames`.
    pub fn mass_matrix_in(&self, frames: &Frames) -> JointMatrix {
        let (rot, origin) = (&frames.rot, &frames.origin);
        // Composite bodies, outermost first, in the base frame: mass, first
        // moment (mass · centre of mass) and inertia about the base origin.
        let mut mass = [0.0; DOFS];
        let mut first = [Vector3::zeros(); DOFS];
        let mut second = [Matrix3::zeros(); DOFS];
        let (mut m_acc, mut h_acc, mut i_acc) = (0.0, Vector3::zeros(), Matrix3::zeros());
        for i in (0..DOFS).rev() {
            let b = &self.bodies[i];
            let r = &rot[i + 1];
            let c = origin[i + 1] + r * b.com;
            let about_com = r * b.inertia * r.transpose();
            m_acc += b.mass;
            h_acc += c * b.mass;
            i_acc += about_com + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * b.mass;
            (mass[i], first[i], second[i]) = (m_acc, h_acc, i_acc);
        }
        // Joint j's axis through origin[j] along z of frame j − 1 (rot[j]).
        let axis = |j: usize| rot[j].column(2).into_owned();
        let mut m = JointMatrix::zeros();
        for j in 0..DOFS {
            let (s, o) = (axis(j), origin[j]);
            // The spatial force the composite body j.. needs for a unit
            // acceleration of joint j: force and moment about the base
            // origin, whose material point moves with v = o × s, ω = s.
            let (cm, h, inertia) = (mass[j], first[j], second[j]);
            let v = o.cross(&s);
            let force = v * cm + s.cross(&h);
            let moment = inertia * s + h.cross(&v);
            for i in 0..=j {
                let (si, oi) = (axis(i), origin[i]);
                // Joint i's axis as a spatial motion, dotted with the force.
                let value = si.dot(&moment) + oi.cross(&si).dot(&force);
                m[(i, j)] = value;
                m[(j, i)] = value;
            }
        }
        m
    }

    /// Joint accelerations under `tau` at `q, qd` with gravity scaled by
    /// `gravity` and `tip` acting on the tool: `M(q)⁻¹ (τ − h(q, q̇))`, where
    /// `h` is the inverse dynamics at zero acceleration. `None` if the mass
    /// matrix is not positive definite (non-finite input).
    pub fn forward_dynamics(
        &self,
        q: &JointVector,
        qd: &JointVector,
        tau: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> Option<JointVector> {
        self.forward_dynamics_in(&self.frames(q), qd, tau, gravity, tip)
    }

    /// The forward dynamics as `M(q)⁻¹ (τ − h(q, q̇))`: the mass matrix of
    /// [`Arm::mass_matrix_in`], its Cholesky factor and the bias torques of
    /// the inverse dynamics at zero acceleration. O(n³) and slower than the
    /// articulated-body algorithm, but made of independent parts: the check
    /// that the fast algorithm computes the same accelerations.
    pub fn forward_dynamics_crba_in(
        &self,
        frames: &Frames,
        qd: &JointVector,
        tau: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> Option<JointVector> {
        let bias = self.inverse_dynamics_in(frames, qd, &JointVector::zeros(), gravity, tip);
        self.mass_matrix_in(frames)
            .cholesky()
            .map(|c| c.solve(&(tau - bias)))
    }

    /// [`Arm::forward_dynamics`] at the posture of `frames`: Featherstone's
    /// articulated-body algorithm, [`Arm::articulated`] and
    /// [`Articulated::accelerations`]. `None` if an articulated inertia is
    /// not positive along its joint's axis, which only a non-finite posture
    /// gives.
    pub fn forward_dynamics_in(
        &self,
        frames: &Frames,
        qd: &JointVector,
        tau: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> Option<JointVector> {
        Some(
            self.articulated(frames)?
                .accelerations(qd, tau, gravity, tip),
        )
    }

    /// The part of the articulated-body algorithm that depends on the
    /// posture alone (its inward pass over the inertias), in spatial
    /// vectors about the base origin: each link's rigid-body inertia `I_i`,
    /// its articulated inertia `I^A_i = I_i + Σ_children I^a_child`,
    /// `U_i = I^A_i S_i` (`S_i` joint `i`'s axis as a unit twist),
    /// `D_i = S_iᵀ U_i` and what it passes to its parent,
    /// `I^a_i = I^A_i − U_i U_iᵀ / D_i`. Computed once per posture, it
    /// serves every forward-dynamics solve there: the physics step's and
    /// the operational-space law's `M⁻¹ Jᵀ`. `None` if some `D_i` is not
    /// positive, which only a non-finite posture gives.
    pub fn articulated(&self, frames: &Frames) -> Option<Articulated> {
        let mut f = Articulated::EMPTY;
        self.articulated_into(frames, &mut f).then_some(f)
    }

    /// [`Arm::articulated`] into `f`, overwriting it in place (the plant
    /// refreshes its copy every physics step; a fresh one costs a fill and
    /// a move of its 3 KiB). `false`, with `f` not to be used, where
    /// [`Arm::articulated`] gives `None`.
    pub fn articulated_into(&self, frames: &Frames, f: &mut Articulated) -> bool {
        f.tool = frames.origin[DOFS];
        let mut child = SpatialInertia::ZERO;
        for i in (0..DOFS).rev() {
            let body = &self.bodies[i];
            let r = &frames.rot[i + 1];
            let com = frames.origin[i + 1] + r * body.com;
            let about_com = r * body.inertia * r.transpose();
            let z = frames.rot[i].column(2).into_owned();
            let s = Twist {
                angular: z,
                linear: frames.origin[i].cross(&z),
            };
            let mut inertia = SpatialInertia::rigid(body.mass, &com, &about_com);
            inertia.add(&child);
            let u = inertia.apply(&s);
            let d = s.dot(&u);
            if !(d > 0.0 && d.is_finite()) {
                return false;
            }
            let inv_d = 1.0 / d;
            inertia.subtract_outer(&u, inv_d);
            child = inertia;
            (f.axis[i], f.u[i], f.inv_d[i], f.passed[i]) = (s, u, inv_d, inertia);
            (f.mass[i], f.com[i], f.about_com[i]) = (body.mass, com, about_com);
        }
        true
    }

    /// Kinetic energy `½ Σ (m v_c² + ωᵀ I ω)`, from the links' velocities
    /// (not from the mass matrix, so it checks it).
    pub fn kinetic_energy(&self, q: &JointVector, qd: &JointVector) -> f64 {
        let frames = self.frames(q);
        let z = Vector3::z();
        let (mut w_prev, mut v_prev) = (Vector3::zeros(), Vector3::zeros());
        let mut energy = 0.0;
        for i in 0..DOFS {
            let rt = frames.local[i].transpose();
            let w = rt * (w_prev + z * qd[i]);
            let v = rt * v_prev + w.cross(&frames.offset[i]);
            let b = &self.bodies[i];
            let vc = v + w.cross(&b.com);
            energy += 0.5 * (b.mass * vc.dot(&vc) + w.dot(&(b.inertia * w)));
            (w_prev, v_prev) = (w, v);
        }
        energy
    }

    /// Potential energy of the links in gravity, zero at the base's height.
    pub fn potential_energy(&self, q: &JointVector) -> f64 {
        let frames = self.frames(q);
        (0..DOFS)
            .map(|i| {
                let b = &self.bodies[i];
                b.mass * GRAVITY * (frames.origin[i + 1] + frames.rot[i + 1] * b.com).z
            })
            .sum()
    }

    /// The tool's pose and motion when the joints move with `q, q̇, q̈`:
    /// the forward recursion of the inverse dynamics without gravity, in
    /// the base frame, so the acceleration includes the velocity product
    /// `J̇ q̇` exactly (no finite differences).
    pub fn tool_motion(&self, q: &JointVector, qd: &JointVector, qdd: &JointVector) -> ToolMotion {
        self.tool_motion_in(&self.frames(q), qd, qdd)
    }

    /// [`Arm::tool_motion`] at the posture of `frames`.
    pub fn tool_motion_in(
        &self,
        frames: &Frames,
        qd: &JointVector,
        qdd: &JointVector,
    ) -> ToolMotion {
        let (mut w, mut wd) = (Vector3::zeros(), Vector3::zeros());
        let (mut v, mut a) = (Vector3::zeros(), Vector3::zeros());
        for i in 0..DOFS {
            // In the base frame: joint i turns about z of frame i − 1.
            let axis = frames.rot[i].column(2).into_owned();
            let w_next = w + axis * qd[i];
            let wd_next = wd + axis * qdd[i] + w.cross(&(axis * qd[i]));
            let step = frames.origin[i + 1] - frames.origin[i];
            let v_next = v + w_next.cross(&step);
            let a_next = a + wd_next.cross(&step) + w_next.cross(&w_next.cross(&step));
            (w, wd, v, a) = (w_next, wd_next, v_next, a_next);
        }
        // The tool plate turns the frame by α = +π/2 about x, in place.
        let plate = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
        ToolMotion {
            position: frames.origin[DOFS],
            velocity: v,
            acceleration: a,
            rotation: frames.rot[DOFS] * plate,
            angular_velocity: w,
            angular_acceleration: wd,
        }
    }

    /// The tool's geometric Jacobian at `q`: rows 0–2 map q̇ to the tool
    /// origin's velocity, rows 3–5 to its angular velocity, base frame.
    pub fn tool_jacobian(&self, q: &JointVector) -> SMatrix<f64, 6, DOFS> {
        self.tool_jacobian_in(&self.frames(q))
    }

    /// [`Arm::tool_jacobian`] at the posture of `frames`.
    pub fn tool_jacobian_in(&self, frames: &Frames) -> SMatrix<f64, 6, DOFS> {
        let tool = frames.origin[DOFS];
        let mut j = SMatrix::<f64, 6, DOFS>::zeros();
        for i in 0..DOFS {
            let axis = frames.rot[i].column(2).into_owned();
            let linear = axis.cross(&(tool - frames.origin[i]));
            for k in 0..3 {
                j[(k, i)] = linear[k];
                j[(k + 3, i)] = axis[k];
            }
        }
        j
    }

    /// The tool frame's origin in the base frame.
    pub fn tool_position(&self, q: &JointVector) -> Vector3<f64> {
        self.frames(q).origin[DOFS]
    }
}

/// A spatial vector about the base origin in base axes: a motion
/// (angular velocity, velocity of the body point at the origin) or a force
/// (moment about the origin, force), which of the two each use says.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Twist {
    angular: Vector3<f64>,
    linear: Vector3<f64>,
}

impl Twist {
    const ZERO: Self = Self {
        angular: Vector3::new(0.0, 0.0, 0.0),
        linear: Vector3::new(0.0, 0.0, 0.0),
    };

    fn plus(&self, o: &Self) -> Self {
        Self {
            angular: self.angular + o.angular,
            linear: self.linear + o.linear,
        }
    }

    fn scaled(&self, k: f64) -> Self {
        Self {
            angular: self.angular * k,
            linear: self.linear * k,
        }
    }

    /// A motion paired with a force (or a force with a motion): power.
    fn dot(&self, o: &Self) -> f64 {
        self.angular.dot(&o.angular) + self.linear.dot(&o.linear)
    }

    /// The motion cross product `self × m` of two motions.
    fn cross_motion(&self, m: &Self) -> Self {
        Self {
            angular: self.angular.cross(&m.angular),
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
        }
    }

    /// The force cross product `self ×* f` of a motion and a force.
    fn cross_force(&self, f: &Self) -> Self {
        Self {
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
            linear: self.angular.cross(&f.linear),
        }
    }
}

/// A spatial inertia about the base origin, `[[A, B], [Bᵀ, C]]`: the force
/// `(A ω + B v, Bᵀ ω + C v)` it takes to accelerate by the motion `(ω, v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SpatialInertia {
    a: Matrix3<f64>,
    b: Matrix3<f64>,
    c: Matrix3<f64>,
}

impl SpatialInertia {
    const ZERO: Self = Self {
        a: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        b: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        c: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A rigid body of `mass` with its centre of mass at `com` and the
    /// inertia `about_com` about it (base axes).
    fn rigid(mass: f64, com: &Vector3<f64>, about_com: &Matrix3<f64>) -> Self {
        // A = I_c + m [c]×[c]×ᵀ, with [c]×[c]×ᵀ = |c|² 1 − c cᵀ.
        let shift = Matrix3::from_diagonal_element(com.dot(com)) - com * com.transpose();
        Self {
            a: about_com + shift * mass,
            b: com.cross_matrix() * mass,
            c: Matrix3::from_diagonal_element(mass),
        }
    }

    fn apply(&self, m: &Twist) -> Twist {
        Twist {
            angular: self.a * m.angular + self.b * m.linear,
            linear: self.b.tr_mul(&m.angular) + self.c * m.linear,
        }
    }

    /// `self −= k u uᵀ` for a force `u`.
    fn subtract_outer(&mut self, u: &Twist, k: f64) {
        let (top, bottom) = (u.angular * k, u.linear * k);
        self.a -= top * u.angular.transpose();
        self.b -= top * u.linear.transpose();
        self.c -= bottom * u.linear.transpose();
    }

    fn add(&mut self, o: &Self) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}

/// The articulated-body algorithm's inertias at one posture
/// ([`Arm::articulated`]): forward dynamics at that posture for any
/// velocity, torque and tip load in two O(n) passes.
#[derive(Debug, Clone, PartialEq)]
pub struct Articulated {
    /// Joint axes as unit twists.
    axis: [Twist; DOFS],
    /// `U_i = I^A_i S_i`.
    u: [Twist; DOFS],
    /// `1 / D_i`.
    inv_d: [f64; DOFS],
    /// `I^a_i`, what link `i` passes to its parent.
    passed: [SpatialInertia; DOFS],
    /// Each link's mass, centre of mass and inertia about it (base axes):
    /// for the velocity-product forces.
    mass: [f64; DOFS],
    com: [Vector3<f64>; DOFS],
    about_com: [Matrix3<f64>; DOFS],
    /// The tool frame's origin, where the tip load acts.
    tool: Vector3<f64>,
}

impl Articulated {
    /// Nothing yet: what [`Arm::articulated_into`] fills.
    pub const EMPTY: Self = Self {
        axis: [Twist::ZERO; DOFS],
        u: [Twist::ZERO; DOFS],
        inv_d: [0.0; DOFS],
        passed: [SpatialInertia::ZERO; DOFS],
        mass: [0.0; DOFS],
        com: [Vector3::new(0.0, 0.0, 0.0); DOFS],
        about_com: [Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0); DOFS],
        tool: Vector3::new(0.0, 0.0, 0.0),
    };

    /// Joint accelerations under `tau` at joint velocities `qd`, with
    /// gravity scaled by `gravity` and `tip` acting on the tool: the
    /// algorithm's velocity pass and its last two passes.
    ///
    /// 1. Outwards: `v_i = v_{i−1} + S_i q̇_i`, the velocity-product
    ///    acceleration `c_i = v_i × S_i q̇_i` and the bias force
    ///    `p_i = v_i ×* I_i v_i` (less the tip load on the last link).
    /// 2. Inwards: `u_i = τ_i − S_iᵀ p^A_i`; the parent's bias gains
    ///    `p^A_i + I^a_i c_i + U_i u_i / D_i`.
    /// 3. Outwards from the base accelerating upwards at `g` (gravity):
    ///    `q̈_i = (u_i − U_iᵀ (a_{i−1} + c_i)) / D_i`,
    ///    `a_i = a_{i−1} + c_i + S_i q̈_i`.
    pub fn accelerations(
        &self,
        qd: &JointVector,
        tau: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> JointVector {
        let mut product = [Twist::ZERO; DOFS];
        let mut bias = [Twist::ZERO; DOFS];
        let mut v = Twist::ZERO;
        for i in 0..DOFS {
            let joint = self.axis[i].scaled(qd[i]);
            v = v.plus(&joint);
            product[i] = v.cross_motion(&joint);
            // The link's momentum about the base origin, from its centre
            // of mass's velocity: cheaper than the 6 × 6 product.
            let (m, c) = (self.mass[i], &self.com[i]);
            let linear = (v.linear + v.angular.cross(c)) * m;
            let momentum = Twist {
                angular: self.about_com[i] * v.angular + c.cross(&linear),
                linear,
            };
            bias[i] = v.cross_force(&momentum);
        }
        if let Some(last) = bias.last_mut() {
            // The environment's force on the tool, as a moment about the base origin.
            last.angular -= tip.moment + self.tool.cross(&tip.force);
            last.linear -= tip.force;
        }
        let mut u = [0.0; DOFS];
        let mut carried = Twist::ZERO;
        for i in (0..DOFS).rev() {
            let p = bias[i].plus(&carried);
            let torque = tau[i] - self.axis[i].dot(&p);
            carried = p
                .plus(&self.passed[i].apply(&product[i]))
                .plus(&self.u[i].scaled(torque * self.inv_d[i]));
            u[i] = torque;
        }
        self.outwards(
            &u,
            Twist {
                angular: Vector3::zeros(),
                linear: Vector3::new(0.0, 0.0, GRAVITY * gravity),
            },
            Some(&product),
        )
    }

    /// `M(q)⁻¹ τ`: the accelerations `τ` gives the arm at rest without
    /// gravity (the passes of [`Articulated::accelerations`] without the
    /// velocity terms).
    pub fn solve(&self, tau: &JointVector) -> JointVector {
        let mut u = [0.0; DOFS];
        let mut carried = Twist::ZERO;
        for i in (0..DOFS).rev() {
            let torque = tau[i] - self.axis[i].dot(&carried);
            carried = carried.plus(&self.u[i].scaled(torque * self.inv_d[i]));
            u[i] = torque;
        }
        self.outwards(&u, Twist::ZERO, None)
    }

    /// The last, outward pass from the base's acceleration `base`.
    fn outwards(
        &self,
        u: &[f64; DOFS],
        base: Twist,
        product: Option<&[Twist; DOFS]>,
    ) -> JointVector {
        let mut a = base;
        let mut qdd = JointVector::zeros();
        for i in 0..DOFS {
            if let Some(c) = product {
                a = a.plus(&c[i]);
            }
            qdd[i] = (u[i] - self.u[i].dot(&a)) * self.inv_d[i];
            a = a.plus(&self.axis[i].scaled(qdd[i]));
        }
        qdd
    }
}

/// The chain's frames at one posture ([`Arm::frames`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frames {
    /// `R_i^{i−1}` per joint.
    local: [Matrix3<f64>; DOFS],
    /// The origin of frame `i` seen from frame `i − 1`'s, in frame `i`.
    offset: [Vector3<f64>; DOFS],
    /// Frame `i`'s orientation in the base frame (`rot[0]` the base's).
    rot: [Matrix3<f64>; DOFS + 1],
    /// Frame `i`'s origin in the base frame.
    origin: [Vector3<f64>; DOFS + 1],
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Barrett's home posture (its 3.14 is a rounded π, not π).
    #[allow(clippy::approx_constant)]
    const HOME: [f64; DOFS] = [0.0, -1.9, 0.0, 3.14, 0.0, 0.0, 0.0];

    fn postures() -> Vec<JointVector> {
        let mut out = vec![JointVector::from(HOME), JointVector::zeros()];
        let mut x = 0x2545_f491_u32;
        for _ in 0..6 {
            out.push(JointVector::from_fn(|_, _| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                (f64::from(x) / f64::from(u32::MAX) - 0.5) * 4.0
            }));
        }
        out
    }

    fn velocity(k: usize) -> JointVector {
        JointVector::from_fn(|i, _| ((i * 7 + k * 3) % 11) as f64 / 5.0 - 1.0)
    }

    #[test]
    fn the_mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy() {
        let arm = Arm::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
        for (k, q) in postures().iter().enumerate() {
            let m = arm.mass_matrix(q);
            assert!((m - m.transpose()).abs().max() < 1e-15);
            assert!(m.cholesky().is_some(), "posture {k}");
            let qd = velocity(k);
            let from_m = 0.5 * qd.dot(&(m * qd));
            let from_links = arm.kinetic_energy(q, &qd);
            assert!(
                (from_m - from_links).abs() < 1e-12 * from_links.max(1.0),
                "posture {k}: {from_m} vs {from_links}"
            );
        }
    }

    #[test]
    fn inverse_dynamics_is_the_columns_of_the_mass_matrix_at_rest_without_gravity() {
        let arm = Arm::wam();
        for q in postures() {
            let m = arm.mass_matrix(&q);
            for j in 0..DOFS {
                let mut e = JointVector::zeros();
                e[j] = 1.0;
                let column =
                    arm.inverse_dynamics(&q, &JointVector::zeros(), &e, 0.0, &TipLoad::default());
                assert!((column - m.column(j)).abs().max() < 1e-12, "column {j}");
            }
        }
    }

    #[test]
    fn gravity_torques_are_the_gradient_of_the_potential_energy() {
        let arm = Arm::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
        let h = 1e-6;
        for q in postures() {
            let tau = arm.inverse_dynamics(
                &q,
                &JointVector::zeros(),
                &JointVector::zeros(),
                1.0,
                &TipLoad::default(),
            );
            for j in 0..DOFS {
                let (mut plus, mut minus) = (q, q);
                plus[j] += h;
                minus[j] -= h;
                let grad = (arm.potential_energy(&plus) - arm.potential_energy(&minus)) / (2.0 * h);
                assert!(
                    (tau[j] - grad).abs() < 1e-7,
                    "joint {j}: {} vs {grad}",
                    tau[j]
                );
            }
        }
    }

    #[test]
    fn forward_dynamics_inverts_inverse_dynamics() {
        let arm = Arm::wam();
        let tip = TipLoad {
            force: Vector3::new(0.3, -0.2, -1.0),
            moment: Vector3::new(0.01, 0.02, -0.01),
        };
        for (k, q) in postures().iter().enumerate() {
            let qd = velocity(k);
            let qdd = velocity(k + 5) * 3.0;
            let tau = arm.inverse_dynamics(q, &qd, &qdd, 1.0, &tip);
            let back = arm.forward_dynamics(q, &qd, &tau, 1.0, &tip).unwrap();
            assert!(
                (back - qdd).abs().max() < 1e-9,
                "posture {k}: {back} vs {qdd}"
            );
        }
    }

    #[test]
    fn the_articulated_body_algorithm_gives_the_mass_matrix_solution() {
        // Random postures, velocities, torques and tip loads, with and
        // without the payload: the O(n) recursion and M⁻¹ (τ − h) agree to
        // round-off.
        let mut x = 0x9e37_79b9_u32;
        let mut draw = |scale: f64| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (f64::from(x) / f64::from(u32::MAX) - 0.5) * 2.0 * scale
        };
        for arm in [Arm::wam(), Arm::wam().with_payload(0.05, [0.01, 0.0, 0.05])] {
            for k in 0..200 {
                let q = JointVector::from_fn(|_, _| draw(3.0));
                let qd = JointVector::from_fn(|_, _| draw(4.0));
                let tau = JointVector::from_fn(|_, _| draw(20.0));
                let tip = TipLoad {
                    force: Vector3::from_fn(|_, _| draw(2.0)),
                    moment: Vector3::from_fn(|_, _| draw(0.1)),
                };
                let frames = arm.frames(&q);
                let gravity = if k % 2 == 0 { 1.0 } else { 0.0 };
                let fast = arm
                    .forward_dynamics_in(&frames, &qd, &tau, gravity, &tip)
                    .unwrap();
                let check = arm
                    .forward_dynamics_crba_in(&frames, &qd, &tau, gravity, &tip)
                    .unwrap();
                let relative = (fast - check).norm() / check.norm();
                assert!(relative < 1e-9, "state {k}: {relative:e}\n{fast}\n{check}");
            }
        }
    }

    #[test]
    fn the_articulated_body_algorithm_refuses_a_non_finite_state() {
        let arm = Arm::wam();
        let frames = arm.frames(&JointVector::from(HOME));
        let mut qd = JointVector::zeros();
        qd[2] = f64::NAN;
        let fd = arm.forward_dynamics_in(
            &frames,
            &qd,
            &JointVector::zeros(),
            1.0,
            &TipLoad::default(),
        );
        assert!(fd.is_none_or(|a| a.iter().any(|v| v.is_nan())));
        let frames = arm.frames(&JointVector::from_element(f64::INFINITY));
        let fd = arm.forward_dynamics_in(
            &frames,
            &JointVector::zeros(),
            &JointVector::zeros(),
            1.0,
            &TipLoad::default(),
        );
        assert!(fd.is_none());
    }

    #[test]
    fn inverse_dynamics_is_the_finite_difference_of_forward_dynamics() {
        // ∂q̈/∂τ from the forward dynamics, by central differences, is M⁻¹:
        // so M times it, with M from the inverse dynamics' columns, is I.
        let arm = Arm::wam();
        let h = 1e-4;
        for (k, q) in postures().iter().enumerate() {
            let qd = velocity(k);
            let tau0 = JointVector::from_fn(|i, _| 0.5 * i as f64);
            let mut dqdd = JointMatrix::zeros();
            for j in 0..DOFS {
                let (mut plus, mut minus) = (tau0, tau0);
                plus[j] += h;
                minus[j] -= h;
                let fd = |t: &JointVector| {
                    arm.forward_dynamics(q, &qd, t, 1.0, &TipLoad::default())
                        .unwrap()
                };
                dqdd.set_column(j, &((fd(&plus) - fd(&minus)) / (2.0 * h)));
            }
            let mut m = JointMatrix::zeros();
            for j in 0..DOFS {
                let mut e = JointVector::zeros();
                e[j] = 1.0;
                let with = arm.inverse_dynamics(q, &qd, &e, 1.0, &TipLoad::default());
                let without =
                    arm.inverse_dynamics(q, &qd, &JointVector::zeros(), 1.0, &TipLoad::default());
                m.set_column(j, &(with - without));
            }
            let identity = m * dqdd;
            assert!(
                (identity - JointMatrix::identity()).abs().max() < 1e-6,
                "posture {k}"
            );
        }
    }

    #[test]
    fn a_tip_force_costs_the_jacobian_transpose_torques() {
        // τ = Jᵀ F for a force at the tool origin, J by finite differences
        // of the tool position.
        let arm = Arm::wam();
        let force = Vector3::new(1.5, -0.5, 2.0);
        let tip = TipLoad {
            force,
            moment: Vector3::zeros(),
        };
        let h = 1e-6;
        for q in postures() {
            let tau =
                arm.inverse_dynamics(&q, &JointVector::zeros(), &JointVector::zeros(), 0.0, &tip);
            for j in 0..DOFS {
                let (mut plus, mut minus) = (q, q);
                plus[j] += h;
                minus[j] -= h;
                let column = (arm.tool_position(&plus) - arm.tool_position(&minus)) / (2.0 * h);
                // The environment pushes the tool: the joints must hold −JᵀF.
                assert!((tau[j] + column.dot(&force)).abs() < 1e-8, "joint {j}");
            }
        }
    }

    /// The largest change of the total energy over 2 s of free motion from
    /// the home posture, integrated by classical Runge–Kutta with step `dt`.
    fn energy_drift(dt: f64) -> f64 {
        let arm = Arm::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
        let mut q = JointVector::from(HOME);
        let mut qd = JointVector::from_fn(|i, _| 0.8 - 0.2 * i as f64);
        let energy =
            |q: &JointVector, qd: &JointVector| arm.kinetic_energy(q, qd) + arm.potential_energy(q);
        let start = energy(&q, &qd);
        let tau = JointVector::zeros();
        let accel = |q: &JointVector, qd: &JointVector| {
            arm.forward_dynamics(q, qd, &tau, 1.0, &TipLoad::default())
                .unwrap()
        };
        let mut worst: f64 = 0.0;
        for _ in 0..(2.0 / dt).round() as usize {
            let (k1q, k1v) = (qd, accel(&q, &qd));
            let (k2q, k2v) = (
                qd + k1v * (dt / 2.0),
                accel(&(q + k1q * (dt / 2.0)), &(qd + k1v * (dt / 2.0))),
            );
            let (k3q, k3v) = (
                qd + k2v * (dt / 2.0),
                accel(&(q + k2q * (dt / 2.0)), &(qd + k2v * (dt / 2.0))),
            );
            let (k4q, k4v) = (qd + k3v * dt, accel(&(q + k3q * dt), &(qd + k3v * dt)));
            q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
            qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
            worst = worst.max((energy(&q, &qd) - start).abs());
        }
        worst
    }

    #[test]
    fn free_motion_without_torque_or_friction_conserves_energy() {
        // The arm falls from home and swings through several joules; what
        // drifts is the integrator's error, which falls as dt⁴: the
        // dynamics themselves conserve energy.
        let (coarse, fine) = (energy_drift(1e-3), energy_drift(5e-4));
        assert!(coarse < 1e-4, "drift {coarse:e} J at 1 kHz");
        assert!(
            fine < coarse / 10.0,
            "drift {coarse:e} J at 1 kHz, {fine:e} J at 2 kHz"
        );
    }

    #[test]
    fn tool_motion_agrees_with_the_jacobian_and_with_differences_of_the_position() {
        let arm = Arm::wam();
        let h = 1e-5;
        for (k, q) in postures().iter().enumerate() {
            let (qd, qdd) = (velocity(k), velocity(k + 3) * 2.0);
            let m = arm.tool_motion(q, &qd, &qdd);
            assert!((m.position - arm.tool_position(q)).norm() < 1e-14);
            let j = arm.tool_jacobian(q);
            let twist = j * qd;
            assert!((twist.fixed_rows::<3>(0) - m.velocity).norm() < 1e-12);
            assert!((twist.fixed_rows::<3>(3) - m.angular_velocity).norm() < 1e-12);
            // Along q(t) = q + q̇ t + ½ q̈ t², the position's second difference.
            let at = |t: f64| arm.tool_position(&(q + qd * t + qdd * (0.5 * t * t)));
            let second = (at(h) - at(0.0) * 2.0 + at(-h)) / (h * h);
            assert!((second - m.acceleration).norm() < 1e-4, "posture {k}");
            // The tool plate: the orientation is a rotation.
            let r = m.rotation;
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
        }
    }
}
