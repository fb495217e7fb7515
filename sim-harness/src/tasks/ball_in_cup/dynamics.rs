//! Rigid-body dynamics of the 7-DOF Barrett WAM, what the realistic plant
//! runs at 1 kHz: forward dynamics by Featherstone's articulated-body
//! algorithm, inverse dynamics by the recursive Newton–Euler algorithm, the
//! tool's motion, and the tool's response to a wrench (`M⁻¹ Jᵀ` and
//! `J M⁻¹ Jᵀ` for operational-space control), all O(n).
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
//! The recursions work in each link's body frame with the spatial algebra
//! of the `spatial` module, specialised to the WAM's twists `α ∈ {0, ±π/2}`:
//! the joint axis is every body frame's own z axis, the step between
//! neighbours a signed permutation, a rotation about z and (for three of
//! the seven joints) a translation, and the links' inertias are constants
//! of their body frames. The work is split by what it depends on, so each
//! part is computed once and shared: [`Posture`] (the joints' sines and
//! cosines and the tool's pose) and [`Articulated`] (the articulated
//! inertias) depend on `q` only, [`Motion`] (the links' velocities, their
//! velocity-product accelerations and bias forces) on `q, q̇`. The physics
//! step and the operational-space law at the same posture use the same
//! ones. Fixed-size arrays throughout: a step allocates nothing.
//!
//! The general algorithms these were first written as (Newton–Euler in
//! link frames, the composite-rigid-body mass matrix and its Cholesky
//! factor) are kept in the tests as their independent reference.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::lanes::Lane;
use super::spatial::{
    add, cross, mul, mul_t, scale, sub, Geom, Inertia, Mat3, Passed, Rigid, Spatial, Sym3, Trig,
    Turn, V3,
};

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
/// A link's inertial parameters in its DH frame (what a payload merges into).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Body {
    mass: f64,
    com: V3,
    /// About the centre of mass, `[xx, yy, zz, xy, xz, yz]`.
    inertia: Sym3,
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

/// What the environment does to the tool: a force and a moment about the
/// tool frame's origin, both in the base frame (N, N·m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TipLoad {
    /// Force on the tool.
    pub force: Vector3<f64>,
    /// Moment on the tool about its origin.
    pub moment: Vector3<f64>,
}

/// A DH table the specialised dynamics cannot run: some twist `α` is not
/// 0 or ±π/2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("link {link}: the dynamics support DH twists α of 0 and ±π/2 only")]
pub struct UnsupportedTwist {
    /// The link, 1 to 7.
    pub link: usize,
}

/// The twists of `links` as turns, if all are supported.
const fn turns_of(links: &[Link; DOFS]) -> Option<[Turn; DOFS]> {
    let mut turns = [Turn::Zero; DOFS];
    let mut i = 0;
    while i < DOFS {
        match Turn::of(links[i].alpha) {
            Some(t) => turns[i] = t,
            None => return None,
        }
        i += 1;
    }
    Some(turns)
}

/// The WAM's twists, checked when the crate is compiled.
const WAM_TURNS: [Turn; DOFS] = match turns_of(&WAM_LINKS) {
    Some(t) => t,
    None => panic!("the WAM's DH twists are 0 or ±π/2"),
};

/// The arm's model: its links with an optional point payload on the tool,
/// and the constants the recursions use.
#[derive(Debug, Clone, PartialEq)]
///
/// `Arm` is the model in `f64`; the plant that runs two rollouts at once
/// holds its constants in the lanes of a vector (`Arm::splat`), and the
/// recursions are the same generic code for both.
pub struct Arm<S = f64> {
    links: [Link; DOFS],
    turns: [Turn; DOFS],
    bodies: [Body; DOFS],
    /// Into each link's body frame from its parent's (the base for link 1).
    geom: [Geom<S>; DOFS],
    /// Each link's inertia in its body frame.
    rigid: [Rigid<S>; DOFS],
    /// The same as general spatial inertias.
    rigid_inertia: [Inertia<S>; DOFS],
    /// Link 7 has no child: its articulated inertia is its own, split once
    /// ([`Inertia::split`]); `None` for a massless link 7.
    last: Option<(Spatial<S>, S, Passed<S>)>,
    /// The tool frame's origin in link 7's body frame.
    tool_offset: V3<S>,
}

/// The posture-only part shared by everything at one `q`: each joint's
/// rotation and the tool's pose ([`Arm::posture`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Posture<S = f64> {
    trig: [Trig<S>; DOFS],
    /// Link 7's body frame's axes in the base frame.
    rot: Mat3<S>,
    /// The tool frame's axes in the base frame.
    tool_rot: Mat3<S>,
    /// The tool frame's origin in the base frame.
    tool: V3<S>,
}

#[allow(private_bounds)]
impl<S: Lane> Posture<S> {
    /// Nothing yet: what [`Arm::posture_into`] fills.
    pub(crate) const EMPTY: Self = Self {
        trig: [Trig::IDENTITY; DOFS],
        rot: [[S::ZERO; 3]; 3],
        tool_rot: [[S::ZERO; 3]; 3],
        tool: [S::ZERO; 3],
    };
}

/// The velocity part at one `q, q̇` ([`Arm::motion_into`]), each link's in
/// its body frame: velocity `v_i`, velocity-product acceleration
/// `c_i = v_i × S q̇_i` and bias force `p_i = v_i ×* I_i v_i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion<S = f64> {
    velocity: [Spatial<S>; DOFS],
    product: [Spatial<S>; DOFS],
    bias: [Spatial<S>; DOFS],
}

// The scalar is the crate's own business: outside it these are `f64`.
#[allow(private_bounds)]
impl<S: Lane> Motion<S> {
    /// Nothing yet: what [`Arm::motion_into`] fills.
    pub const EMPTY: Self = Self {
        velocity: [Spatial::ZERO; DOFS],
        product: [Spatial::ZERO; DOFS],
        bias: [Spatial::ZERO; DOFS],
    };
}

/// The articulated-body algorithm's inertias at one posture
/// ([`Arm::articulated_into`]): forward dynamics there for any velocity,
/// torque and tip load in two O(n) passes.
#[derive(Debug, Clone, PartialEq)]
pub struct Articulated<S = f64> {
    /// `U_i = I^A_i S_i`, the articulated inertia's z column.
    u: [Spatial<S>; DOFS],
    /// `1 / D_i`, `D_i = S_iᵀ U_i`.
    inv_d: [S; DOFS],
    /// `I^a_i = I^A_i − U_i U_iᵀ / D_i`, what link `i` passes to its parent.
    passed: [Passed<S>; DOFS],
}

// The scalar is the crate's own business: outside it these are `f64`.
#[allow(private_bounds)]
impl<S: Lane> Articulated<S> {
    /// Nothing yet: what [`Arm::articulated_into`] fills.
    pub const EMPTY: Self = Self {
        u: [Spatial::ZERO; DOFS],
        inv_d: [S::ZERO; DOFS],
        passed: [Passed::ZERO; DOFS],
    };
}

/// The arm's response, at rest and without gravity, to a wrench on the tool
/// ([`Arm::tool_response`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// Joint accelerations, `M⁻¹ Jᵀ w`.
    pub qdd: JointVector,
    /// The tool origin's acceleration, base frame (the first rows of
    /// `J M⁻¹ Jᵀ w`).
    pub linear: Vector3<f64>,
    /// The tool's angular acceleration, base frame (the last rows).
    pub angular: Vector3<f64>,
}

/// The base accelerating upwards at `g` instead of gravity pulling down.
/// Joint 1 turns about the base's z axis, so this is also link 1's.
fn base_acceleration<S: Lane>(gravity: f64) -> Spatial<S> {
    Spatial {
        ang: [S::ZERO; 3],
        lin: [S::ZERO, S::ZERO, S::splat(GRAVITY * gravity)],
    }
}

fn vector(v: V3) -> Vector3<f64> {
    Vector3::from(v)
}

fn matrix(m: &Mat3) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| m[c][r])
}

/// `m (|r|² 1 − r rᵀ)`: the parallel-axis term.
fn shift(m: f64, r: V3) -> Sym3 {
    let [x, y, z] = r;
    [
        m * (y * y + z * z),
        m * (x * x + z * z),
        m * (x * x + y * y),
        -m * x * y,
        -m * x * z,
        -m * y * z,
    ]
}

impl Arm {
    /// The bare WAM of [`WAM_LINKS`].
    pub fn wam() -> Self {
        Self::build(WAM_LINKS, WAM_TURNS)
    }

    /// An arm of these links; their twists must be 0 or ±π/2.
    pub fn new(links: [Link; DOFS]) -> Result<Self, UnsupportedTwist> {
        let mut turns = [Turn::Zero; DOFS];
        for (i, (t, l)) in turns.iter_mut().zip(&links).enumerate() {
            *t = Turn::of(l.alpha).ok_or(UnsupportedTwist { link: i + 1 })?;
        }
        Ok(Self::build(links, turns))
    }

    fn build(links: [Link; DOFS], turns: [Turn; DOFS]) -> Self {
        let bodies = links.map(|l| Body {
            mass: l.mass,
            com: l.com,
            inertia: l.inertia,
        });
        let mut arm = Self {
            links,
            turns,
            bodies,
            geom: [Geom::BASE; DOFS],
            rigid: [Rigid::new(0.0, [0.0; 3], &[0.0; 6]); DOFS],
            rigid_inertia: [Rigid::new(0.0, [0.0; 3], &[0.0; 6]).inertia(); DOFS],
            last: None,
            tool_offset: [0.0; 3],
        };
        arm.derive();
        arm
    }

    /// The constants of the recursions, from the links and bodies.
    fn derive(&mut self) {
        for i in 0..DOFS {
            let (link, turn, body) = (&self.links[i], self.turns[i], &self.bodies[i]);
            // Link i's DH frame in its body frame: (a, 0, d), then Rx(α).
            let origin = [link.a, 0.0, link.d];
            let com = add(origin, turn.apply(body.com));
            let about_com = turn.sym(&body.inertia);
            self.rigid[i] = Rigid::new(body.mass, com, &about_com);
            self.rigid_inertia[i] = self.rigid[i].inertia();
            if let Some(next) = self.geom.get_mut(i + 1) {
                *next = Geom {
                    a: link.a,
                    d: link.d,
                    turn,
                    shifted: link.a != 0.0 || link.d != 0.0,
                };
            } else {
                self.tool_offset = origin;
            }
        }
        self.last = self.rigid_inertia[DOFS - 1].split();
    }

    /// This arm with a point mass of `mass` kg fixed at `at` (m, link 7's
    /// frame, which shares its origin with the tool frame) merged into
    /// link 7: mass, centre of mass and, by the parallel-axis theorem,
    /// inertia about the new centre of mass.
    pub fn with_payload(mut self, mass: f64, at: [f64; 3]) -> Self {
        if let Some(b) = self.bodies.last_mut() {
            let total = b.mass + mass;
            if total > 0.0 {
                let com = scale(add(scale(b.com, b.mass), scale(at, mass)), 1.0 / total);
                let (own, load) = (shift(b.mass, sub(b.com, com)), shift(mass, sub(at, com)));
                b.inertia = core::array::from_fn(|k| b.inertia[k] + own[k] + load[k]);
                b.com = com;
                b.mass = total;
            }
        }
        self.derive();
        self
    }

    /// The links.
    pub fn links(&self) -> &[Link; DOFS] {
        &self.links
    }

    /// The posture-only quantities at `q`: each joint's sine and cosine
    /// (one `sincos` each, most of this pass's cost) and the tool's pose,
    /// by the chain of body frames from the base.
    pub fn posture(&self, q: &JointVector) -> Posture {
        self.posture_of(&(*q).into())
    }

    /// The velocity pass at `posture` with joint velocities `qd`, into
    /// `out`: `v_i = X_i v_{i−1} + S q̇_i`, `c_i = v_i × S q̇_i` and
    /// `p_i = v_i ×* I_i v_i` (the environment's load is added where it is
    /// known, in the passes that use these).
    pub fn motion_into(&self, posture: &Posture, qd: &JointVector, out: &mut Motion) {
        self.velocity_pass(&posture.trig, &(*qd).into(), out);
    }

    /// [`Arm::motion_into`] into a new value.
    pub fn motion(&self, posture: &Posture, qd: &JointVector) -> Motion {
        let mut out = Motion::EMPTY;
        self.motion_into(posture, qd, &mut out);
        out
    }

    /// The articulated-body algorithm's inward pass over the inertias at
    /// `posture`, into `f` in place (the plant refreshes its copy every
    /// physics step): `I^A_i = I_i + X_{i+1}ᵀ I^a_{i+1} X_{i+1}`,
    /// `U_i = I^A_i S`, `D_i = Sᵀ U_i`, `I^a_i = I^A_i − U_i U_iᵀ / D_i`.
    /// Computed once per posture, it serves every forward-dynamics solve
    /// there: the physics step's and the operational-space law's. `false`,
    /// with `f` not to be used, if some `D_i` is not positive, which only a
    /// non-finite posture gives.
    pub fn articulated_into(&self, posture: &Posture, f: &mut Articulated) -> bool {
        self.articulated_of_into(posture, f)
    }

    /// [`Arm::articulated_into`] into a new value; `None` where it fails.
    pub fn articulated(&self, posture: &Posture) -> Option<Articulated> {
        let mut f = Articulated::EMPTY;
        self.articulated_into(posture, &mut f).then_some(f)
    }

    /// The environment's load on the tool as a force on link 7 in its body
    /// frame, about its origin.
    fn tip_wrench(&self, posture: &Posture, tip: &TipLoad) -> Spatial {
        self.tip_wrenches(posture, core::slice::from_ref(tip))
    }

    /// Joint accelerations under `tau` at `posture`, `motion`, with gravity
    /// scaled by `gravity` and `tip` acting on the tool: the
    /// articulated-body algorithm's last two passes.
    ///
    /// 1. Inwards: `p^A_i = p_i + X_{i+1}ᵀ p^a_{i+1}` (less the tip load on
    ///    link 7), `u_i = τ_i − Sᵀ p^A_i`,
    ///    `p^a_i = p^A_i + I^a_i c_i + U_i u_i / D_i`.
    /// 2. Outwards from the base accelerating upwards at `g` (gravity):
    ///    `a'_i = X_i a_{i−1} + c_i`, `q̈_i = (u_i − U_iᵀ a'_i) / D_i`,
    ///    `a_i = a'_i + S q̈_i`.
    pub fn accelerations(
        &self,
        posture: &Posture,
        articulated: &Articulated,
        motion: &Motion,
        tau: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> JointVector {
        let wrench = self.tip_wrench(posture, tip);
        let tau = (*tau).into();
        JointVector::from(self.accelerations_of(
            posture,
            articulated,
            motion,
            &tau,
            gravity,
            &wrench,
        ))
    }

    /// The articulated-body algorithm's inward pass for the wrench `tip`
    /// on the tool with the arm at rest without gravity: the
    /// "innovations" `ε = L Jᵀ w` of the factorisation
    /// `M⁻¹ = Lᵀ D⁻¹ L` the algorithm computes (`u_i` of
    /// [`Arm::accelerations`] for this load alone). Linear in `w`; so for
    /// two wrenches `w₁ᵀ J M⁻¹ Jᵀ w₂ = Σ_i ε₁_i ε₂_i / D_i`
    /// ([`Arm::innovation_product`]) and `M⁻¹ Jᵀ w` is
    /// [`Arm::accelerations_of_innovations`] of `ε`: the operational-space
    /// law gets `Λ⁻¹` from inward passes alone and `M⁻¹ Jᵀ z` from one
    /// outward pass.
    pub fn tool_innovations(
        &self,
        posture: &Posture,
        articulated: &Articulated,
        tip: &TipLoad,
    ) -> JointVector {
        let [u] = self.tool_innovations_of(posture, articulated, &[*tip]);
        u
    }

    /// [`Arm::tool_innovations`] of several wrenches in one pass (the
    /// links' constants loaded once for all).
    pub fn tool_innovations_of<const N: usize>(
        &self,
        posture: &Posture,
        articulated: &Articulated,
        tips: &[TipLoad; N],
    ) -> [JointVector; N] {
        let wrenches = tips.map(|tip| self.tip_wrench(posture, &tip));
        self.innovations_of(posture, articulated, &wrenches)
            .map(JointVector::from)
    }

    /// `Σ_i a_i b_i / D_i` for two innovations ([`Arm::tool_innovations`]):
    /// the bilinear form of `J M⁻¹ Jᵀ` between their wrenches.
    pub fn innovation_product(articulated: &Articulated, a: &JointVector, b: &JointVector) -> f64 {
        Arm::innovation_product_of(articulated, &(*a).into(), &(*b).into())
    }

    /// The joint accelerations of the innovations `u` at rest without
    /// gravity: the articulated-body algorithm's outward pass,
    /// `q̈_i = (u_i − U_iᵀ X_i a_{i−1}) / D_i`, `a_i = X_i a_{i−1} + S q̈_i`.
    pub fn accelerations_of_innovations(
        &self,
        posture: &Posture,
        articulated: &Articulated,
        u: &JointVector,
    ) -> JointVector {
        self.outwards_at_rest(posture, articulated, u).0
    }

    /// [`Arm::accelerations_of_innovations`] and link 7's acceleration.
    fn outwards_at_rest(
        &self,
        posture: &Posture,
        articulated: &Articulated,
        u: &JointVector,
    ) -> (JointVector, Spatial) {
        let f = articulated;
        let mut a = Spatial::ZERO;
        let mut qdd = JointVector::zeros();
        for i in 0..DOFS {
            if i > 0 {
                a = self.geom[i].motion_in(&posture.trig[i], &a);
            }
            let acc = (u[i] - f.u[i].dot(&a)) * f.inv_d[i];
            a.ang[2] += acc;
            qdd[i] = acc;
        }
        (qdd, a)
    }

    /// The joint accelerations and the tool's acceleration that the
    /// wrench `tip` on the tool gives the arm at rest without gravity at
    /// `posture`: `M⁻¹ Jᵀ w` and `J M⁻¹ Jᵀ w`, by the articulated-body
    /// algorithm's two last passes without the velocity terms (O(n), no
    /// mass matrix).
    pub fn tool_response(
        &self,
        posture: &Posture,
        articulated: &Articulated,
        tip: &TipLoad,
    ) -> Response {
        let u = self.tool_innovations(posture, articulated, tip);
        let (qdd, a) = self.outwards_at_rest(posture, articulated, &u);
        // At rest the tool point's acceleration is the field's there.
        let linear = add(a.lin, cross(a.ang, self.tool_offset));
        Response {
            qdd,
            linear: vector(mul(&posture.rot, linear)),
            angular: vector(mul(&posture.rot, a.ang)),
        }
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
        if *tip == TipLoad::default() {
            // Without a load on the tool the passes need the joints'
            // rotations only, not the tool's pose (the joint controller's
            // model at the desired posture).
            let (q, qd, qdd) = ((*q).into(), (*qd).into(), (*qdd).into());
            return JointVector::from(self.unloaded_inverse_dynamics(&q, &qd, &qdd, gravity));
        }
        let posture = self.posture(q);
        let motion = self.motion(&posture, qd);
        self.inverse_dynamics_in(&posture, &motion, qdd, gravity, tip)
    }

    /// [`Arm::inverse_dynamics`] at `posture`, `motion`: outwards
    /// `a_i = X_i a_{i−1} + c_i + S q̈_i`, `f_i = I_i a_i + p_i`, inwards
    /// `f_{i−1} += X_iᵀ f_i`, `τ_i = Sᵀ f_i`.
    pub fn inverse_dynamics_in(
        &self,
        posture: &Posture,
        motion: &Motion,
        qdd: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> JointVector {
        let wrench = self.tip_wrench(posture, tip);
        let qdd = (*qdd).into();
        JointVector::from(
            self.newton_euler(&posture.trig, motion, &qdd, gravity, &wrench)
                .0,
        )
    }

    /// [`Arm::inverse_dynamics_in`] and the tool's motion at those
    /// accelerations, which its outward pass carries
    /// ([`Arm::tool_motion_in`] without a pass of its own).
    pub fn inverse_dynamics_with_tool(
        &self,
        posture: &Posture,
        motion: &Motion,
        qdd: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> (JointVector, ToolMotion) {
        let wrench = self.tip_wrench(posture, tip);
        let qdd = (*qdd).into();
        let (tau, a) = self.newton_euler(&posture.trig, motion, &qdd, gravity, &wrench);
        let tau = JointVector::from(tau);
        // Link 7's acceleration less the base's upward one (a uniform
        // field, the same at every point): the kinematic acceleration.
        let up = mul_t(&posture.rot, base_acceleration(gravity).lin);
        let a = Spatial {
            ang: a.ang,
            lin: sub(a.lin, up),
        };
        (tau, self.tool_motion_from(posture, motion, &a))
    }

    /// `Jᵀ w`: the joint torques that balance nothing but the wrench `tip`
    /// applied by the arm at the tool (the inward force pass alone).
    pub fn jacobian_transpose(&self, posture: &Posture, tip: &TipLoad) -> JointVector {
        JointVector::from(self.jacobian_transpose_of(posture, &self.tip_wrench(posture, tip)))
    }

    /// Joint accelerations under `tau` at `q, qd` with gravity scaled by
    /// `gravity` and `tip` acting on the tool: the articulated-body
    /// algorithm ([`Arm::articulated_into`], [`Arm::accelerations`]).
    /// `None` if an articulated inertia is not positive along its joint's
    /// axis, which only a non-finite posture gives.
    pub fn forward_dynamics(
        &self,
        q: &JointVector,
        qd: &JointVector,
        tau: &JointVector,
        gravity: f64,
        tip: &TipLoad,
    ) -> Option<JointVector> {
        let posture = self.posture(q);
        let articulated = self.articulated(&posture)?;
        let motion = self.motion(&posture, qd);
        Some(self.accelerations(&posture, &articulated, &motion, tau, gravity, tip))
    }

    /// The tool's pose and motion when the joints move with `q, q̇, q̈`:
    /// the forward recursion of the inverse dynamics without gravity, so
    /// the acceleration includes the velocity product `J̇ q̇` exactly (no
    /// finite differences).
    pub fn tool_motion(&self, q: &JointVector, qd: &JointVector, qdd: &JointVector) -> ToolMotion {
        let posture = self.posture(q);
        self.tool_motion_in(&posture, &self.motion(&posture, qd), qdd)
    }

    /// [`Arm::tool_motion`] at `posture`, `motion`.
    pub fn tool_motion_in(
        &self,
        posture: &Posture,
        motion: &Motion,
        qdd: &JointVector,
    ) -> ToolMotion {
        self.tool_kinematics(posture, motion, &(*qdd).into()).into()
    }

    /// The tool's motion from link 7's velocity in `motion` and its
    /// acceleration `a`.
    fn tool_motion_from(&self, posture: &Posture, motion: &Motion, a: &Spatial) -> ToolMotion {
        self.tool_kinematics_from(posture, motion, a).into()
    }

    /// The tool frame's origin in the base frame.
    pub fn tool_position(&self, q: &JointVector) -> Vector3<f64> {
        vector(self.posture(q).tool)
    }
}

/// The load of `force` and `moment` on the tool (base frame; `None` for
/// zero, whose rotation is skipped) as a force on link 7 in its body frame
/// `rot`, about its origin, `tool_offset` from the tool's. The controllers'
/// models carry no load, the string pulls without a moment, the law's unit
/// wrenches are one or the other.
fn wrench_in<T: Lane>(
    rot: &Mat3<T>,
    tool_offset: V3<T>,
    force: Option<V3<T>>,
    moment: Option<V3<T>>,
) -> Spatial<T> {
    let force = force.map_or([T::ZERO; 3], |f| mul_t(rot, f));
    let mut ang = cross(tool_offset, force);
    if let Some(m) = moment {
        ang = add(ang, mul_t(rot, m));
    }
    Spatial { ang, lin: force }
}

/// The tool's pose and motion in the base frame, in the scalar of the
/// recursions ([`ToolMotion`] in `f64`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ToolKinematics<S> {
    pub(crate) position: V3<S>,
    pub(crate) velocity: V3<S>,
    pub(crate) acceleration: V3<S>,
    /// By columns: the tool frame's axes.
    pub(crate) rotation: Mat3<S>,
    pub(crate) angular_velocity: V3<S>,
    pub(crate) angular_acceleration: V3<S>,
}

impl<S: Lane> ToolKinematics<S> {
    /// Lane `l`.
    pub(crate) fn lane(&self, l: usize) -> ToolKinematics<f64> {
        let v = |v: V3<S>| v.map(|x| x.lane(l));
        ToolKinematics {
            position: v(self.position),
            velocity: v(self.velocity),
            acceleration: v(self.acceleration),
            rotation: self.rotation.map(v),
            angular_velocity: v(self.angular_velocity),
            angular_acceleration: v(self.angular_acceleration),
        }
    }
}

impl From<ToolKinematics<f64>> for ToolMotion {
    fn from(k: ToolKinematics<f64>) -> Self {
        Self {
            position: vector(k.position),
            velocity: vector(k.velocity),
            acceleration: vector(k.acceleration),
            rotation: matrix(&k.rotation),
            angular_velocity: vector(k.angular_velocity),
            angular_acceleration: vector(k.angular_acceleration),
        }
    }
}

impl Arm {
    /// This arm's constants in every lane of `S`: the model of a plant
    /// that runs several rollouts at once.
    pub(crate) fn splat<S: Lane>(&self) -> Arm<S> {
        let geom = self.geom.map(|g| Geom {
            a: S::splat(g.a),
            d: S::splat(g.d),
            turn: g.turn,
            shifted: g.shifted,
        });
        let rigid = self.rigid.map(|r| r.splat::<S>());
        Arm {
            links: self.links,
            turns: self.turns,
            bodies: self.bodies,
            geom,
            rigid,
            rigid_inertia: rigid.map(|r| r.inertia()),
            last: self
                .last
                .map(|(u, inv_d, passed)| (u.splat(), S::splat(inv_d), passed.splat())),
            tool_offset: self.tool_offset.map(S::splat),
        }
    }
}

/// The recursions, in one rollout's `f64` or in lanes (`Lane`); the
/// `f64` methods above are these with `nalgebra`'s types at the edges.
// The scalar is the crate's own business: outside it these are `f64`.
#[allow(private_bounds)]
impl<S: Lane> Arm<S> {
    /// [`Arm::posture`].
    pub(crate) fn posture_of(&self, q: &[S; DOFS]) -> Posture<S> {
        let mut posture = Posture::EMPTY;
        self.posture_into(q, &mut posture);
        posture
    }

    /// [`Arm::posture_of`] written over `out`, where it already is (a
    /// posture is most of a kilobyte in lanes, not worth a copy a step).
    pub(crate) fn posture_into(&self, q: &[S; DOFS], out: &mut Posture<S>) {
        let (one, zero) = (S::ONE, S::ZERO);
        let mut r: Mat3<S> = [[one, zero, zero], [zero, one, zero], [zero, zero, one]];
        let mut o = [zero; 3];
        for (i, (t, g)) in out.trig.iter_mut().zip(&self.geom).enumerate() {
            if g.shifted {
                o = add(o, add(scale(r[0], g.a), scale(r[2], g.d)));
            }
            *t = Trig::of(q[i]);
            r = t.columns(&g.turn.columns(&r));
        }
        out.tool = add(o, mul(&r, self.tool_offset));
        // Link 7's DH frame turns by its α, the tool plate by +π/2 more.
        out.tool_rot = Turn::Plus.columns(&self.turns[DOFS - 1].columns(&r));
        out.rot = r;
    }

    /// [`Arm::motion_into`].
    pub(crate) fn velocity_pass_at(
        &self,
        posture: &Posture<S>,
        qd: &[S; DOFS],
        out: &mut Motion<S>,
    ) {
        self.velocity_pass(&posture.trig, qd, out);
    }

    /// [`Arm::motion_into`] from the joints' rotations alone.
    pub(crate) fn velocity_pass(
        &self,
        trig: &[Trig<S>; DOFS],
        qd: &[S; DOFS],
        out: &mut Motion<S>,
    ) {
        let mut v = Spatial::ZERO;
        for i in 0..DOFS {
            if i > 0 {
                v = self.geom[i].motion_in(&trig[i], &v);
            }
            v.ang[2] = v.ang[2] + qd[i];
            out.velocity[i] = v;
            out.product[i] = v.cross_joint(qd[i]);
            out.bias[i] = v.cross_force(&self.rigid[i].apply(&v));
        }
    }

    /// [`Arm::articulated_into`].
    pub(crate) fn articulated_of_into(&self, posture: &Posture<S>, f: &mut Articulated<S>) -> bool {
        let Some((u, inv_d, passed)) = self.last else {
            return false;
        };
        let last = DOFS - 1;
        (f.u[last], f.inv_d[last], f.passed[last]) = (u, inv_d, passed);
        let mut child = passed;
        for i in (0..last).rev() {
            // The child's articulated inertia summed straight into this
            // link's own (one call site, so it is inlined and the 21
            // entries stay out of memory).
            let mut inertia = self.rigid_inertia[i];
            child.add_to_parent(&self.geom[i + 1], &posture.trig[i + 1], &mut inertia);
            if i == 0 {
                // Link 1 passes nothing on: the fixed base takes it.
                let Some((u, inv_d)) = inertia.axis() else {
                    return false;
                };
                (f.u[i], f.inv_d[i]) = (u, inv_d);
                break;
            }
            let Some((u, inv_d, passed)) = inertia.split() else {
                return false;
            };
            (f.u[i], f.inv_d[i], f.passed[i]) = (u, inv_d, passed);
            child = passed;
        }
        true
    }

    /// [`Arm::tip_wrench`] of each lane's load (`tips[l]`; past its end,
    /// none). Which rotations are skipped depends on each load, so where
    /// the lanes' loads skip differently each lane is done alone, in `f64`.
    pub(crate) fn tip_wrenches(&self, posture: &Posture<S>, tips: &[TipLoad]) -> Spatial<S> {
        let zero = Vector3::zeros();
        let skips = |t: &TipLoad| (t.force == zero, t.moment == zero);
        let lanes = tips.get(..S::LANES).unwrap_or(&[]);
        if let Some(first) = lanes.first() {
            if lanes.iter().all(|t| skips(t) == skips(first)) {
                // Every lane skips the same rotations: the same operations
                // in lanes.
                let (no_force, no_moment) = skips(first);
                let pack = |f: fn(&TipLoad) -> Vector3<f64>| -> V3<S> {
                    core::array::from_fn(|k| S::from_fn(|l| lanes.get(l).map_or(0.0, |t| f(t)[k])))
                };
                return wrench_in(
                    &posture.rot,
                    self.tool_offset,
                    (!no_force).then(|| pack(|t| t.force)),
                    (!no_moment).then(|| pack(|t| t.moment)),
                );
            }
        }
        let mut each = [Spatial::<f64>::ZERO; 2];
        for (l, (w, tip)) in each.iter_mut().zip(tips).take(S::LANES).enumerate() {
            let lane = |v: V3<S>| v.map(|x| x.lane(l));
            let (no_force, no_moment) = skips(tip);
            *w = wrench_in(
                &posture.rot.map(lane),
                lane(self.tool_offset),
                (!no_force).then(|| tip.force.into()),
                (!no_moment).then(|| tip.moment.into()),
            );
        }
        let pack = |f: fn(&Spatial<f64>) -> V3| -> V3<S> {
            core::array::from_fn(|k| S::from_fn(|l| each.get(l).map_or(0.0, |w| f(w)[k])))
        };
        Spatial {
            ang: pack(|w| w.ang),
            lin: pack(|w| w.lin),
        }
    }

    /// [`Arm::tip_wrenches`] of the same unit load in every lane: a unit
    /// force along the base's axis `r` (0–2) or a unit moment about axis
    /// `r − 3` (3–5). The same operations on the same values, without
    /// finding out per lane which rotations the load skips.
    pub(crate) fn unit_wrench(&self, posture: &Posture<S>, r: usize) -> Spatial<S> {
        let unit: V3<S> = core::array::from_fn(|k| if k == r % 3 { S::ONE } else { S::ZERO });
        let (force, moment) = if r < 3 {
            (Some(unit), None)
        } else {
            (None, Some(unit))
        };
        wrench_in(&posture.rot, self.tool_offset, force, moment)
    }

    /// [`Arm::tool_innovations_of`] of the loads on link 7 `wrenches`
    /// (its body frame).
    pub(crate) fn innovations_of<const N: usize>(
        &self,
        posture: &Posture<S>,
        articulated: &Articulated<S>,
        wrenches: &[Spatial<S>; N],
    ) -> [[S; DOFS]; N] {
        let f = articulated;
        let mut u = [[S::ZERO; DOFS]; N];
        // Wrench by wrench down the whole chain: one wrench's carried
        // force stays in registers, where five side by side would not.
        for (w, u) in wrenches.iter().zip(u.iter_mut()) {
            let mut c = Spatial::ZERO.minus(w);
            for i in (0..DOFS).rev() {
                let torque = -c.ang[2];
                u[i] = torque;
                if i > 0 {
                    let passed = c.plus(&f.u[i].scaled(torque * f.inv_d[i]));
                    c = self.geom[i].force_out(&posture.trig[i], &passed);
                }
            }
        }
        u
    }

    /// [`Arm::innovation_product`], summed as `Iterator::sum` sums.
    pub(crate) fn innovation_product_of(
        articulated: &Articulated<S>,
        a: &[S; DOFS],
        b: &[S; DOFS],
    ) -> S {
        (0..DOFS)
            .map(|i| a[i] * b[i] * articulated.inv_d[i])
            .fold(S::splat(-0.0), |sum, x| sum + x)
    }

    /// [`Arm::jacobian_transpose`] of the load on link 7 `wrench` (its
    /// body frame).
    pub(crate) fn jacobian_transpose_of(
        &self,
        posture: &Posture<S>,
        wrench: &Spatial<S>,
    ) -> [S; DOFS] {
        let mut tau = [S::ZERO; DOFS];
        let mut carried = *wrench;
        for (i, tau) in tau.iter_mut().enumerate().rev() {
            *tau = carried.ang[2];
            if i > 0 {
                carried = self.geom[i].force_out(&posture.trig[i], &carried);
            }
        }
        tau
    }

    /// [`Arm::inverse_dynamics_with_tool`] without a load on the tool.
    pub(crate) fn unloaded_inverse_dynamics_with_tool(
        &self,
        posture: &Posture<S>,
        motion: &Motion<S>,
        qdd: &[S; DOFS],
        gravity: f64,
    ) -> ([S; DOFS], ToolKinematics<S>) {
        // No load: `tip_wrenches` of it, which rotates neither part.
        let wrench = wrench_in(&posture.rot, self.tool_offset, None, None);
        let (tau, a) = self.newton_euler(&posture.trig, motion, qdd, gravity, &wrench);
        // Link 7's acceleration less the base's upward one (a uniform
        // field, the same at every point): the kinematic acceleration.
        let up = mul_t(&posture.rot, base_acceleration(gravity).lin);
        let a = Spatial {
            ang: a.ang,
            lin: sub(a.lin, up),
        };
        (tau, self.tool_kinematics_from(posture, motion, &a))
    }

    /// [`Arm::accelerations`] with the environment's load on link 7 as
    /// `wrench` in its body frame.
    pub(crate) fn accelerations_of(
        &self,
        posture: &Posture<S>,
        articulated: &Articulated<S>,
        motion: &Motion<S>,
        tau: &[S; DOFS],
        gravity: f64,
        wrench: &Spatial<S>,
    ) -> [S; DOFS] {
        let f = articulated;
        let mut u = [S::ZERO; DOFS];
        let mut carried = Spatial::ZERO;
        for i in (0..DOFS).rev() {
            let mut p = motion.bias[i].plus(&carried);
            if i == DOFS - 1 {
                p = p.minus(wrench);
            }
            let torque = tau[i] - p.ang[2];
            u[i] = torque;
            if i > 0 {
                let passed = p
                    .plus(&f.passed[i].apply_product(&motion.product[i]))
                    .plus(&f.u[i].scaled(torque * f.inv_d[i]));
                carried = self.geom[i].force_out(&posture.trig[i], &passed);
            }
        }
        let mut a = base_acceleration(gravity);
        let mut qdd = [S::ZERO; DOFS];
        for (i, qdd) in qdd.iter_mut().enumerate() {
            if i > 0 {
                a = self.geom[i].motion_in(&posture.trig[i], &a);
            }
            a = a.plus(&motion.product[i]);
            let acc = (u[i] - f.u[i].dot(&a)) * f.inv_d[i];
            a.ang[2] = a.ang[2] + acc;
            *qdd = acc;
        }
        qdd
    }

    /// [`Arm::inverse_dynamics`] without a load on the tool: the passes
    /// need the joints' rotations only, not the tool's pose (the joint
    /// controller's model at the desired posture).
    pub(crate) fn unloaded_inverse_dynamics(
        &self,
        q: &[S; DOFS],
        qd: &[S; DOFS],
        qdd: &[S; DOFS],
        gravity: f64,
    ) -> [S; DOFS] {
        let trig = core::array::from_fn(|i| Trig::of(q[i]));
        let mut motion = Motion::EMPTY;
        self.velocity_pass(&trig, qd, &mut motion);
        self.newton_euler(&trig, &motion, qdd, gravity, &Spatial::ZERO)
            .0
    }

    /// The recursive Newton–Euler algorithm with the environment's wrench
    /// on link 7 (its body frame): the torques and link 7's acceleration.
    pub(crate) fn newton_euler(
        &self,
        trig: &[Trig<S>; DOFS],
        motion: &Motion<S>,
        qdd: &[S; DOFS],
        gravity: f64,
        wrench: &Spatial<S>,
    ) -> ([S; DOFS], Spatial<S>) {
        let mut a = base_acceleration(gravity);
        let mut force = [Spatial::ZERO; DOFS];
        for (i, f) in force.iter_mut().enumerate() {
            if i > 0 {
                a = self.geom[i].motion_in(&trig[i], &a);
            }
            a = a.plus(&motion.product[i]);
            a.ang[2] = a.ang[2] + qdd[i];
            *f = self.rigid[i].apply(&a).plus(&motion.bias[i]);
        }
        if let Some(last) = force.last_mut() {
            *last = last.minus(wrench);
        }
        let mut tau = [S::ZERO; DOFS];
        let mut carried = Spatial::ZERO;
        for i in (0..DOFS).rev() {
            let f = force[i].plus(&carried);
            tau[i] = f.ang[2];
            if i > 0 {
                carried = self.geom[i].force_out(&trig[i], &f);
            }
        }
        (tau, a)
    }

    /// [`Arm::tool_motion_in`].
    pub(crate) fn tool_kinematics(
        &self,
        posture: &Posture<S>,
        motion: &Motion<S>,
        qdd: &[S; DOFS],
    ) -> ToolKinematics<S> {
        let mut a = Spatial::ZERO;
        for (i, &qdd) in qdd.iter().enumerate() {
            if i > 0 {
                a = self.geom[i].motion_in(&posture.trig[i], &a);
            }
            a = a.plus(&motion.product[i]);
            a.ang[2] = a.ang[2] + qdd;
        }
        self.tool_kinematics_from(posture, motion, &a)
    }

    /// The tool's motion from link 7's velocity in `motion` and its
    /// acceleration `a`.
    pub(crate) fn tool_kinematics_from(
        &self,
        posture: &Posture<S>,
        motion: &Motion<S>,
        a: &Spatial<S>,
    ) -> ToolKinematics<S> {
        let v = motion.velocity[DOFS - 1];
        let r = self.tool_offset;
        // The tool point's velocity and (classical) acceleration from the
        // body's spatial velocity and acceleration at link 7's origin.
        let velocity = add(v.lin, cross(v.ang, r));
        let acceleration = add(add(a.lin, cross(a.ang, r)), cross(v.ang, velocity));
        let rot = &posture.rot;
        ToolKinematics {
            position: posture.tool,
            velocity: mul(rot, velocity),
            acceleration: mul(rot, acceleration),
            rotation: posture.tool_rot,
            angular_velocity: mul(rot, v.ang),
            angular_acceleration: mul(rot, a.ang),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::reference::General;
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

    /// Random states: posture, velocity, torque, tip load.
    fn states(seed: u32, n: usize) -> Vec<(JointVector, JointVector, JointVector, TipLoad)> {
        let mut x = seed;
        let mut draw = |scale: f64| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (f64::from(x) / f64::from(u32::MAX) - 0.5) * 2.0 * scale
        };
        (0..n)
            .map(|_| {
                let q = JointVector::from_fn(|_, _| draw(3.0));
                let qd = JointVector::from_fn(|_, _| draw(4.0));
                let tau = JointVector::from_fn(|_, _| draw(20.0));
                let tip = TipLoad {
                    force: Vector3::from_fn(|_, _| draw(2.0)),
                    moment: Vector3::from_fn(|_, _| draw(0.1)),
                };
                (q, qd, tau, tip)
            })
            .collect()
    }

    fn arms() -> [(Arm, General); 2] {
        let (m, at) = (0.05, [0.01, 0.0, 0.05]);
        [
            (Arm::wam(), General::wam()),
            (
                Arm::wam().with_payload(m, at),
                General::wam().with_payload(m, at),
            ),
        ]
    }

    #[test]
    fn only_twists_of_zero_and_a_right_angle_are_accepted() {
        assert_eq!(Arm::new(WAM_LINKS), Ok(Arm::wam()));
        let mut links = WAM_LINKS;
        links[3].alpha = 0.3;
        assert_eq!(Arm::new(links), Err(UnsupportedTwist { link: 4 }));
    }

    #[test]
    fn inverse_dynamics_is_the_columns_of_the_mass_matrix_at_rest_without_gravity() {
        let (arm, general) = (Arm::wam(), General::wam());
        for q in postures() {
            let m = general.mass_matrix(&q);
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
    fn inverse_dynamics_agrees_with_newton_euler_in_link_frames() {
        for (arm, general) in arms() {
            for (k, (q, qd, qdd, tip)) in states(0x51ed_270b, 200).into_iter().enumerate() {
                let gravity = if k % 2 == 0 { 1.0 } else { 0.0 };
                let fast = arm.inverse_dynamics(&q, &qd, &qdd, gravity, &tip);
                let check = general.inverse_dynamics(&q, &qd, &qdd, gravity, &tip);
                let relative = (fast - check).norm() / check.norm();
                assert!(relative < 1e-12, "state {k}: {relative:e}");
            }
        }
    }

    #[test]
    fn gravity_torques_are_the_gradient_of_the_potential_energy() {
        let arm = Arm::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
        let general = General::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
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
                let grad = (general.potential_energy(&plus) - general.potential_energy(&minus))
                    / (2.0 * h);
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
        // without the payload: the O(n) recursion in body frames and
        // M⁻¹ (τ − h) from the general algorithms agree to round-off.
        for (arm, general) in arms() {
            for (k, (q, qd, tau, tip)) in states(0x9e37_79b9, 200).into_iter().enumerate() {
                let gravity = if k % 2 == 0 { 1.0 } else { 0.0 };
                let fast = arm.forward_dynamics(&q, &qd, &tau, gravity, &tip).unwrap();
                let check = general
                    .forward_dynamics(&q, &qd, &tau, gravity, &tip)
                    .unwrap();
                let relative = (fast - check).norm() / check.norm();
                assert!(relative < 1e-9, "state {k}: {relative:e}\n{fast}\n{check}");
            }
        }
    }

    #[test]
    fn the_tool_response_is_the_mass_matrix_solution_of_the_jacobian_transpose() {
        for (arm, general) in arms() {
            for (k, (q, _, _, tip)) in states(0x0bad_cafe, 50).into_iter().enumerate() {
                let posture = arm.posture(&q);
                let articulated = arm.articulated(&posture).unwrap();
                let r = arm.tool_response(&posture, &articulated, &tip);
                let j = general.tool_jacobian(&q);
                let wrench = SVector::<f64, 6>::from_fn(|i, _| {
                    if i < 3 {
                        tip.force[i]
                    } else {
                        tip.moment[i - 3]
                    }
                });
                let m = general.mass_matrix(&q);
                let check = m.cholesky().unwrap().solve(&(j.transpose() * wrench));
                assert!((r.qdd - check).norm() < 1e-9 * check.norm(), "state {k}");
                let tool = j * check;
                let got =
                    SVector::<f64, 6>::from_fn(
                        |i, _| {
                            if i < 3 {
                                r.linear[i]
                            } else {
                                r.angular[i - 3]
                            }
                        },
                    );
                assert!((got - tool).norm() < 1e-9 * tool.norm(), "state {k}");
            }
        }
    }

    #[test]
    fn the_innovations_give_the_operational_space_inverse_inertia_and_its_solve() {
        for (arm, _) in arms() {
            for (k, pair) in states(0x1357_9bdf, 40).chunks(2).enumerate() {
                let [(q, _, _, w1), (_, _, _, w2)] = pair else {
                    continue;
                };
                let posture = arm.posture(q);
                let articulated = arm.articulated(&posture).unwrap();
                let (e1, e2) = (
                    arm.tool_innovations(&posture, &articulated, w1),
                    arm.tool_innovations(&posture, &articulated, w2),
                );
                let r2 = arm.tool_response(&posture, &articulated, w2);
                // w₁ᵀ (J M⁻¹ Jᵀ w₂) from the response's tool acceleration.
                let direct = w1.force.dot(&r2.linear) + w1.moment.dot(&r2.angular);
                let product = Arm::innovation_product(&articulated, &e1, &e2);
                assert!(
                    (product - direct).abs() < 1e-9 * direct.abs().max(1e-3),
                    "{k}"
                );
                let qdd = arm.accelerations_of_innovations(&posture, &articulated, &e2);
                assert!((qdd - r2.qdd).norm() < 1e-12 * r2.qdd.norm(), "{k}");
            }
        }
    }

    #[test]
    fn the_jacobian_transpose_and_the_tool_motion_of_the_newton_euler_pass() {
        for (arm, general) in arms() {
            for (k, (q, qd, qdd, tip)) in states(0x2468_ace0, 50).into_iter().enumerate() {
                let posture = arm.posture(&q);
                let j = general.tool_jacobian(&q);
                let wrench = SVector::<f64, 6>::from_fn(|i, _| {
                    if i < 3 {
                        tip.force[i]
                    } else {
                        tip.moment[i - 3]
                    }
                });
                let check = j.transpose() * wrench;
                let got = arm.jacobian_transpose(&posture, &tip);
                assert!((got - check).norm() < 1e-12 * check.norm(), "state {k}");
                let motion = arm.motion(&posture, &qd);
                let (tau, tool) =
                    arm.inverse_dynamics_with_tool(&posture, &motion, &qdd, 1.0, &tip);
                assert_eq!(
                    tau,
                    arm.inverse_dynamics_in(&posture, &motion, &qdd, 1.0, &tip)
                );
                let alone = arm.tool_motion_in(&posture, &motion, &qdd);
                assert!(
                    (tool.acceleration - alone.acceleration).norm() < 1e-12,
                    "{k}"
                );
                assert_eq!(tool.velocity, alone.velocity);
                assert_eq!(tool.angular_acceleration, alone.angular_acceleration);
            }
        }
    }

    #[test]
    fn the_articulated_body_algorithm_refuses_a_non_finite_state() {
        let arm = Arm::wam();
        let mut qd = JointVector::zeros();
        qd[2] = f64::NAN;
        let fd = arm.forward_dynamics(
            &JointVector::from(HOME),
            &qd,
            &JointVector::zeros(),
            1.0,
            &TipLoad::default(),
        );
        assert!(fd.is_none_or(|a| a.iter().any(|v| v.is_nan())));
        let fd = arm.forward_dynamics(
            &JointVector::from_element(f64::INFINITY),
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

    #[test]
    fn a_unit_wrench_has_the_bits_of_its_tip_load_in_every_lane() {
        use super::super::lanes::F64x2;
        let bits =
            |w: &Spatial<F64x2>| [w.ang, w.lin].map(|v| v.map(|x| x.lanes().map(f64::to_bits)));
        let (arm, pair) = (Arm::wam(), Arm::wam().splat::<F64x2>());
        let qs = postures();
        for (k, a) in qs.iter().enumerate() {
            let b = &qs[(k + 1) % qs.len()];
            let q: [F64x2; DOFS] = core::array::from_fn(|j| F64x2::new([a[j], b[j]]));
            let posture = pair.posture_of(&q);
            let alone = arm.posture_of(&(*a).into());
            for r in 0..6 {
                let mut e = Vector3::zeros();
                e[r % 3] = 1.0;
                let tip = if r < 3 {
                    TipLoad {
                        force: e,
                        moment: Vector3::zeros(),
                    }
                } else {
                    TipLoad {
                        force: Vector3::zeros(),
                        moment: e,
                    }
                };
                let unit = pair.unit_wrench(&posture, r);
                assert_eq!(
                    bits(&unit),
                    bits(&pair.tip_wrenches(&posture, &[tip; 2])),
                    "{k} {r}"
                );
                let one = |w: Spatial| [w.ang, w.lin].map(|v| v.map(f64::to_bits));
                let expected = one(arm.tip_wrenches(&alone, &[tip]));
                assert_eq!(one(arm.unit_wrench(&alone, r)), expected, "{k} {r}");
                assert_eq!(bits(&unit).map(|v| v.map(|l| l[0])), expected, "{k} {r}");
            }
        }
    }

    /// The largest change of the total energy over 2 s of free motion from
    /// the home posture, integrated by classical Runge–Kutta with step `dt`.
    fn energy_drift(dt: f64) -> f64 {
        let arm = Arm::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
        let general = General::wam().with_payload(0.05, [0.0, 0.0, 0.05]);
        let mut q = JointVector::from(HOME);
        let mut qd = JointVector::from_fn(|i, _| 0.8 - 0.2 * i as f64);
        let energy = |q: &JointVector, qd: &JointVector| {
            general.kinetic_energy(q, qd) + general.potential_energy(q)
        };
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
        let (arm, general) = (Arm::wam(), General::wam());
        let h = 1e-5;
        for (k, q) in postures().iter().enumerate() {
            let (qd, qdd) = (velocity(k), velocity(k + 3) * 2.0);
            let m = arm.tool_motion(q, &qd, &qdd);
            let reference = general.tool_motion(q, &qd, &qdd);
            assert!((m.position - reference.position).norm() < 1e-14);
            assert!((m.acceleration - reference.acceleration).norm() < 1e-12);
            assert!((m.angular_acceleration - reference.angular_acceleration).norm() < 1e-12);
            assert!((m.rotation - reference.rotation).norm() < 1e-14);
            let j = general.tool_jacobian(q);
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
