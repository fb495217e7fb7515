//! The arm's dynamics as first written, by general algorithms over the
//! chain's frames: the recursive Newton–Euler algorithm in link frames, the
//! composite-rigid-body mass matrix with its Cholesky factor, the energies
//! from the links' velocities and the tool's Jacobian. Test-only: it is the
//! independent reference the DH-specialised production code of
//! [`super::dynamics`] is checked against (one implementation in the
//! plant, this one only in the tests).

use nalgebra::{Matrix3, SMatrix, Vector3};

use super::dynamics::{
    JointMatrix, JointVector, Link, TipLoad, ToolMotion, DOFS, GRAVITY, WAM_LINKS,
};

/// A link's inertial parameters as used by the recursions.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Body {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

/// The arm's model for the general algorithms.
#[derive(Debug, Clone, PartialEq)]
pub struct General {
    links: [Link; DOFS],
    bodies: [Body; DOFS],
    /// `(sin α, cos α)` per link: constants, computed once.
    alpha_trig: [(f64, f64); DOFS],
}

impl General {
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

    /// [`General::inverse_dynamics`] at the posture of `frames`.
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

    /// [`General::mass_matrix`] at the posture of `frames`.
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

    /// Joint accelerations `M(q)⁻¹ (τ − h(q, q̇))`: the mass matrix, its
    /// Cholesky factor and the bias torques of the inverse dynamics at zero
    /// acceleration. O(n³), but made of independent parts.
    pub fn forward_dynamics(
        &self,
        q: &JointVector,
        qd: &JointVector,
        tau: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> Option<JointVector> {
        let frames = self.frames(q);
        let bias = self.inverse_dynamics_in(&frames, qd, &JointVector::zeros(), gravity, tip);
        self.mass_matrix_in(&frames)
            .cholesky()
            .map(|c| c.solve(&(tau - bias)))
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

    /// [`General::tool_motion`] at the posture of `frames`.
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

    /// [`General::tool_jacobian`] at the posture of `frames`.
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
}

/// The chain's frames at one posture ([`General::frames`]).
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
