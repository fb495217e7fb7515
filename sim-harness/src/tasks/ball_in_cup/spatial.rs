//! Spatial vector algebra (Featherstone's six-dimensional motions, forces
//! and inertias) specialised to a Denavit–Hartenberg chain whose twists
//! `α` are 0 or ±π/2, as the WAM's are: what the arm's dynamics
//! ([`super::dynamics`]) run at 1 kHz.
//!
//! Every link has its own "body frame": frame `i − 1` turned by `θ_i` about
//! its z axis, so joint `i` turns about the body frame's own z axis through
//! its origin and the joint's motion subspace is the constant unit vector
//! `(0, 0, 1, 0, 0, 0)`. From one body frame to the next is then a
//! translation `p = (a, 0, d)` (the parent's DH row), a turn `Rx(α)` that is
//! a signed permutation of the axes (no multiplications) and a rotation
//! `Rz(θ)` about z, which mixes two coordinates of each 3-vector. So moving
//! a motion or a force between neighbouring links costs 8 multiplications
//! for the rotation and 4 for the translation where there is one (3 of the
//! WAM's 7 joints), instead of the 6 × 6 product's 36; moving an
//! articulated inertia costs about 20 for the rotation (it turns by `2θ` in
//! the xy plane) and 32 for a translation. Constant quantities (the links'
//! inertias in their body frames) are computed once, in [`super::dynamics`].
//!
//! Conventions: a spatial vector is `(angular, linear)` about the frame's
//! origin; a matrix is stored by columns (`m[k]` is column `k`); a
//! symmetric 3 × 3 matrix is `[xx, yy, zz, xy, xz, yz]`.
//!
//! Everything is generic over the scalar ([`Lane`]): one rollout's `f64`,
//! or two rollouts side by side ([`super::lanes::F64x2`]) with each lane's
//! bits those of its rollout alone. The geometry (which twist, whether a
//! step translates) is the arm's, the same in every lane.

use super::lanes::Lane;

/// A 3-vector.
pub(crate) type V3<S = f64> = [S; 3];
/// A 3 × 3 matrix by columns.
pub(crate) type Mat3<S = f64> = [V3<S>; 3];

#[inline(always)]
pub(crate) fn add<S: Lane>(a: V3<S>, b: V3<S>) -> V3<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline(always)]
pub(crate) fn sub<S: Lane>(a: V3<S>, b: V3<S>) -> V3<S> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline(always)]
pub(crate) fn scale<S: Lane>(a: V3<S>, k: S) -> V3<S> {
    [a[0] * k, a[1] * k, a[2] * k]
}
#[inline(always)]
pub(crate) fn dot<S: Lane>(a: V3<S>, b: V3<S>) -> S {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline(always)]
pub(crate) fn cross<S: Lane>(a: V3<S>, b: V3<S>) -> V3<S> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// `m v`.
#[inline(always)]
pub(crate) fn mul<S: Lane>(m: &Mat3<S>, v: V3<S>) -> V3<S> {
    add(add(scale(m[0], v[0]), scale(m[1], v[1])), scale(m[2], v[2]))
}
/// `mᵀ v`.
#[inline(always)]
pub(crate) fn mul_t<S: Lane>(m: &Mat3<S>, v: V3<S>) -> V3<S> {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// A spatial motion (angular velocity, velocity of the body point at the
/// origin) or force (moment about the origin, force).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Spatial<S = f64> {
    pub(crate) ang: V3<S>,
    pub(crate) lin: V3<S>,
}

impl<S: Lane> Spatial<S> {
    pub(crate) const ZERO: Self = Self {
        ang: [S::ZERO; 3],
        lin: [S::ZERO; 3],
    };

    pub(crate) fn plus(&self, o: &Self) -> Self {
        Self {
            ang: add(self.ang, o.ang),
            lin: add(self.lin, o.lin),
        }
    }

    pub(crate) fn minus(&self, o: &Self) -> Self {
        Self {
            ang: sub(self.ang, o.ang),
            lin: sub(self.lin, o.lin),
        }
    }

    pub(crate) fn scaled(&self, k: S) -> Self {
        Self {
            ang: scale(self.ang, k),
            lin: scale(self.lin, k),
        }
    }

    /// A motion paired with a force: power.
    pub(crate) fn dot(&self, o: &Self) -> S {
        dot(self.ang, o.ang) + dot(self.lin, o.lin)
    }

    /// The force cross product `self ×* f` of a motion and a force.
    pub(crate) fn cross_force(&self, f: &Self) -> Self {
        Self {
            ang: add(cross(self.ang, f.ang), cross(self.lin, f.lin)),
            lin: cross(self.ang, f.lin),
        }
    }

    /// The velocity-product acceleration `self × (S q̇)` of a body moving
    /// with `self` whose joint turns about z at `qd`: only x and y
    /// components.
    pub(crate) fn cross_joint(&self, qd: S) -> Self {
        Self {
            ang: [self.ang[1] * qd, -self.ang[0] * qd, S::ZERO],
            lin: [self.lin[1] * qd, -self.lin[0] * qd, S::ZERO],
        }
    }
}

impl Spatial {
    /// This vector in every lane.
    pub(crate) fn splat<S: Lane>(&self) -> Spatial<S> {
        Spatial {
            ang: self.ang.map(S::splat),
            lin: self.lin.map(S::splat),
        }
    }
}

/// A DH twist `α` the specialised algebra supports: `Rx(α)` as a signed
/// permutation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Turn {
    /// `α = 0`.
    Zero,
    /// `α = +π/2`: `Rx (x, y, z) = (x, −z, y)`.
    Plus,
    /// `α = −π/2`: `Rx (x, y, z) = (x, z, −y)`.
    Minus,
}

impl Turn {
    /// The turn of `alpha`, if it is one of the supported three.
    pub(crate) const fn of(alpha: f64) -> Option<Self> {
        const HALF_PI: f64 = core::f64::consts::FRAC_PI_2;
        if alpha == 0.0 {
            Some(Self::Zero)
        } else if alpha == HALF_PI {
            Some(Self::Plus)
        } else if alpha == -HALF_PI {
            Some(Self::Minus)
        } else {
            None
        }
    }

    /// `Rx(α) v`.
    pub(crate) fn apply<S: Lane>(self, v: V3<S>) -> V3<S> {
        match self {
            Self::Zero => v,
            Self::Plus => [v[0], -v[2], v[1]],
            Self::Minus => [v[0], v[2], -v[1]],
        }
    }

    /// `Rx(α)ᵀ v`.
    pub(crate) fn undo<S: Lane>(self, v: V3<S>) -> V3<S> {
        match self {
            Self::Zero => v,
            Self::Plus => [v[0], v[2], -v[1]],
            Self::Minus => [v[0], -v[2], v[1]],
        }
    }

    /// `m Rx(α)`: the columns permuted.
    pub(crate) fn columns<S: Lane>(self, m: &Mat3<S>) -> Mat3<S> {
        let neg = |v: V3<S>| [-v[0], -v[1], -v[2]];
        match self {
            Self::Zero => *m,
            Self::Plus => [m[0], m[2], neg(m[1])],
            Self::Minus => [m[0], neg(m[2]), m[1]],
        }
    }

    /// `Rx m Rxᵀ` for a symmetric `m`.
    pub(crate) fn sym<S: Lane>(self, m: &Sym3<S>) -> Sym3<S> {
        let [xx, yy, zz, xy, xz, yz] = *m;
        match self {
            Self::Zero => *m,
            Self::Plus => [xx, zz, yy, -xz, xy, -yz],
            Self::Minus => [xx, zz, yy, xz, -xy, -yz],
        }
    }

    /// `Rx m Rxᵀ` for `m` by rows (`m[r][c]`).
    fn rows<S: Lane>(self, m: &[V3<S>; 3]) -> [V3<S>; 3] {
        let [[b00, b01, b02], [b10, b11, b12], [b20, b21, b22]] = *m;
        match self {
            Self::Zero => *m,
            Self::Plus => [[b00, -b02, b01], [-b20, b22, -b21], [b10, -b12, b11]],
            Self::Minus => [[b00, b02, -b01], [b20, b22, -b21], [-b10, -b12, b11]],
        }
    }
}

/// The constant part of the step from a link's parent body frame into its
/// own: the parent's DH translation `(a, 0, d)` and turn `Rx(α)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Geom<S = f64> {
    pub(crate) a: S,
    pub(crate) d: S,
    pub(crate) turn: Turn,
    /// `a` or `d` is not zero (the WAM has three such steps).
    pub(crate) shifted: bool,
}

impl<S: Lane> Geom<S> {
    /// The base into link 1's body frame: nothing but `Rz(θ₁)`.
    pub(crate) const BASE: Self = Self {
        a: S::ZERO,
        d: S::ZERO,
        turn: Turn::Zero,
        shifted: false,
    };

    /// `p × v` for `p = (a, 0, d)`.
    #[inline(always)]
    fn p_cross(&self, v: V3<S>) -> V3<S> {
        let (a, d) = (self.a, self.d);
        [-d * v[1], d * v[0] - a * v[2], a * v[1]]
    }

    /// A motion of the parent body frame in the child's, turned by `t`.
    pub(crate) fn motion_in(&self, t: &Trig<S>, m: &Spatial<S>) -> Spatial<S> {
        let mut v = m.lin;
        if self.shifted {
            // The velocity of the point at the child's origin: v − p × ω.
            v = sub(v, self.p_cross(m.ang));
        }
        Spatial {
            ang: t.undo(self.turn.undo(m.ang)),
            lin: t.undo(self.turn.undo(v)),
        }
    }

    /// A force of the child body frame, turned by `t`, in the parent's.
    pub(crate) fn force_out(&self, t: &Trig<S>, f: &Spatial<S>) -> Spatial<S> {
        let lin = self.turn.apply(t.apply(f.lin));
        let mut ang = self.turn.apply(t.apply(f.ang));
        if self.shifted {
            ang = add(ang, self.p_cross(lin));
        }
        Spatial { ang, lin }
    }
}

/// One joint's angle: `Rz(θ)` and the double angle an inertia turns by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Trig<S = f64> {
    pub(crate) c: S,
    pub(crate) s: S,
    c2: S,
    s2: S,
}

impl<S: Lane> Trig<S> {
    pub(crate) const IDENTITY: Self = Self {
        c: S::ONE,
        s: S::ZERO,
        c2: S::ONE,
        s2: S::ZERO,
    };

    pub(crate) fn of(theta: S) -> Self {
        // One argument reduction for both: the same bits as `sin`, `cos`.
        let (s, c) = theta.sincos();
        Self {
            c,
            s,
            c2: c * c - s * s,
            s2: S::splat(2.0) * s * c,
        }
    }

    /// `Rz(θ) v`.
    #[inline(always)]
    pub(crate) fn apply(&self, v: V3<S>) -> V3<S> {
        [
            self.c * v[0] - self.s * v[1],
            self.s * v[0] + self.c * v[1],
            v[2],
        ]
    }

    /// `Rz(θ)ᵀ v`.
    #[inline(always)]
    pub(crate) fn undo(&self, v: V3<S>) -> V3<S> {
        [
            self.c * v[0] + self.s * v[1],
            self.c * v[1] - self.s * v[0],
            v[2],
        ]
    }

    /// `m Rz(θ)`: columns 0 and 1 mixed.
    pub(crate) fn columns(&self, m: &Mat3<S>) -> Mat3<S> {
        [
            add(scale(m[0], self.c), scale(m[1], self.s)),
            sub(scale(m[1], self.c), scale(m[0], self.s)),
            m[2],
        ]
    }

    /// The xy block of `Rz m Rzᵀ` for a symmetric block `(xx, yy, xy)`:
    /// its mean is invariant, its traceless part turns by `2θ`.
    fn block(&self, xx: S, yy: S, xy: S) -> (S, S, S) {
        let half = S::splat(0.5);
        let (mean, dif) = (half * (xx + yy), half * (xx - yy));
        let dif2 = dif * self.c2 - xy * self.s2;
        let xy2 = dif * self.s2 + xy * self.c2;
        (mean + dif2, mean - dif2, xy2)
    }

    /// `Rz m Rzᵀ` for a symmetric `m`.
    fn sym(&self, m: &Sym3<S>) -> Sym3<S> {
        let [xx, yy, zz, xy, xz, yz] = *m;
        let (xx, yy, xy) = self.block(xx, yy, xy);
        let [xz, yz, _] = self.apply([xz, yz, S::ZERO]);
        [xx, yy, zz, xy, xz, yz]
    }
}

/// A symmetric 3 × 3 matrix, `[xx, yy, zz, xy, xz, yz]`.
pub(crate) type Sym3<S = f64> = [S; 6];

#[inline(always)]
fn sym_mul<S: Lane>(m: &Sym3<S>, v: V3<S>) -> V3<S> {
    let [xx, yy, zz, xy, xz, yz] = *m;
    [
        xx * v[0] + xy * v[1] + xz * v[2],
        xy * v[0] + yy * v[1] + yz * v[2],
        xz * v[0] + yz * v[1] + zz * v[2],
    ]
}

#[inline(always)]
fn sym_add<S: Lane>(a: &Sym3<S>, b: &Sym3<S>) -> Sym3<S> {
    [
        a[0] + b[0],
        a[1] + b[1],
        a[2] + b[2],
        a[3] + b[3],
        a[4] + b[4],
        a[5] + b[5],
    ]
}

/// A rigid body's inertia in its body frame, as the recursions use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rigid<S = f64> {
    pub(crate) mass: S,
    /// First moment, mass times the centre of mass.
    pub(crate) first: V3<S>,
    /// Inertia about the frame's origin.
    pub(crate) about_origin: Sym3<S>,
}

impl Rigid {
    /// The body of `mass` with its centre of mass at `com` and the inertia
    /// `about_com` about it.
    pub(crate) fn new(mass: f64, com: V3, about_com: &Sym3) -> Self {
        // I_O = I_c + m (|c|² 1 − c cᵀ).
        let [x, y, z] = com;
        let shift = [
            y * y + z * z,
            x * x + z * z,
            x * x + y * y,
            -x * y,
            -x * z,
            -y * z,
        ];
        Self {
            mass,
            first: scale(com, mass),
            about_origin: sym_add(about_com, &shift.map(|v| v * mass)),
        }
    }

    /// This body in every lane.
    pub(crate) fn splat<S: Lane>(&self) -> Rigid<S> {
        Rigid {
            mass: S::splat(self.mass),
            first: self.first.map(S::splat),
            about_origin: self.about_origin.map(S::splat),
        }
    }
}

impl<S: Lane> Rigid<S> {
    /// The force it takes to accelerate the body by the motion `m` (also
    /// its momentum at the velocity `m`).
    #[inline(always)]
    pub(crate) fn apply(&self, m: &Spatial<S>) -> Spatial<S> {
        Spatial {
            ang: add(sym_mul(&self.about_origin, m.ang), cross(self.first, m.lin)),
            lin: sub(scale(m.lin, self.mass), cross(self.first, m.ang)),
        }
    }

    /// As a general spatial inertia.
    pub(crate) fn inertia(&self) -> Inertia<S> {
        let [hx, hy, hz] = self.first;
        let (m, zero) = (self.mass, S::ZERO);
        Inertia {
            a: self.about_origin,
            // B = [h]×, by rows.
            b: [[zero, -hz, hy], [hz, zero, -hx], [-hy, hx, zero]],
            c: [m, m, m, zero, zero, zero],
        }
    }
}

/// A spatial inertia `[[A, B], [Bᵀ, C]]` (`A`, `C` symmetric, `B` by
/// rows): the force `(A ω + B v, Bᵀ ω + C v)` it takes to accelerate by
/// the motion `(ω, v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Inertia<S = f64> {
    pub(crate) a: Sym3<S>,
    pub(crate) b: [V3<S>; 3],
    pub(crate) c: Sym3<S>,
}

impl<S: Lane> Inertia<S> {
    #[inline(always)]
    pub(crate) fn add(&mut self, o: &Self) {
        self.a = sym_add(&self.a, &o.a);
        self.c = sym_add(&self.c, &o.c);
        for (row, other) in self.b.iter_mut().zip(&o.b) {
            *row = add(*row, *other);
        }
    }

    /// The articulated inertia's response to the joint's unit motion
    /// `U = I S` (its z column) and what the body passes to its parent,
    /// `I − U Uᵀ / D` with `D = Sᵀ U`, whose z row and column are zero:
    /// `None` if `D` is not positive (a non-finite posture).
    pub(crate) fn split(&self) -> Option<(Spatial<S>, S, Passed<S>)> {
        let [xx, yy, _, xy, xz, yz] = self.a;
        let [b0, b1, b2] = self.b;
        let (u, inv_d) = self.axis()?;
        let (kx, ky) = (xz * inv_d, yz * inv_d);
        let kb = scale(b2, inv_d);
        let [c_xx, c_yy, c_zz, c_xy, c_xz, c_yz] = self.c;
        let passed = Passed {
            a: [xx - kx * xz, yy - ky * yz, xy - kx * yz],
            b: [sub(b0, scale(b2, kx)), sub(b1, scale(b2, ky))],
            c: [
                c_xx - kb[0] * b2[0],
                c_yy - kb[1] * b2[1],
                c_zz - kb[2] * b2[2],
                c_xy - kb[0] * b2[1],
                c_xz - kb[0] * b2[2],
                c_yz - kb[1] * b2[2],
            ],
        };
        Some((u, inv_d, passed))
    }

    /// `U = I S` and `1 / D` alone ([`Inertia::split`] without what is
    /// passed on).
    pub(crate) fn axis(&self) -> Option<(Spatial<S>, S)> {
        let [_, _, zz, _, xz, yz] = self.a;
        let d = zz;
        if !d.all_positive_finite() {
            return None;
        }
        let u = Spatial {
            ang: [xz, yz, zz],
            lin: self.b[2],
        };
        Some((u, S::ONE / d))
    }
}

/// An articulated inertia with zero z row and column (what a link passes to
/// its parent): `A`'s xy block `[xx, yy, xy]`, `B`'s rows 0 and 1, `C`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Passed<S = f64> {
    a: [S; 3],
    b: [V3<S>; 2],
    c: Sym3<S>,
}

impl Passed {
    /// This inertia in every lane.
    pub(crate) fn splat<S: Lane>(&self) -> Passed<S> {
        Passed {
            a: self.a.map(S::splat),
            b: self.b.map(|r| r.map(S::splat)),
            c: self.c.map(S::splat),
        }
    }
}

impl<S: Lane> Passed<S> {
    pub(crate) const ZERO: Self = Self {
        a: [S::ZERO; 3],
        b: [[S::ZERO; 3]; 2],
        c: [S::ZERO; 6],
    };

    /// `self m` for a velocity-product acceleration `m` (zero z
    /// components, [`Spatial::cross_joint`]).
    #[inline(always)]
    pub(crate) fn apply_product(&self, m: &Spatial<S>) -> Spatial<S> {
        let [xx, yy, xy] = self.a;
        let [b0, b1] = self.b;
        let [c_xx, c_yy, _, c_xy, c_xz, c_yz] = self.c;
        let ([w0, w1, _], [v0, v1, _]) = (m.ang, m.lin);
        Spatial {
            ang: [
                xx * w0 + xy * w1 + b0[0] * v0 + b0[1] * v1,
                xy * w0 + yy * w1 + b1[0] * v0 + b1[1] * v1,
                S::ZERO,
            ],
            lin: [
                b0[0] * w0 + b1[0] * w1 + c_xx * v0 + c_xy * v1,
                b0[1] * w0 + b1[1] * w1 + c_xy * v0 + c_yy * v1,
                b0[2] * w0 + b1[2] * w1 + c_xz * v0 + c_yz * v1,
            ],
        }
    }

    /// Adds this inertia of the child body frame, turned by `t`, to its
    /// `parent`'s ([`Passed::in_parent`]).
    #[inline(always)]
    pub(crate) fn add_to_parent(&self, g: &Geom<S>, t: &Trig<S>, parent: &mut Inertia<S>) {
        parent.add(&self.in_parent(g, t));
    }

    /// This inertia of the child body frame, turned by `t`, in the parent's
    /// (`Xᵀ I X`): rotated by `Rz(θ)` exploiting the zero row and column,
    /// permuted by the turn, then moved to the parent's origin.
    #[inline(always)]
    pub(crate) fn in_parent(&self, g: &Geom<S>, t: &Trig<S>) -> Inertia<S> {
        let (axx, ayy, axy) = t.block(self.a[0], self.a[1], self.a[2]);
        let [b0, b1] = self.b;
        // B's xy block: the mean and the antisymmetric part are
        // invariant, the traceless symmetric part turns by 2θ.
        let (half, zero) = (S::splat(0.5), S::ZERO);
        let mean = half * (b0[0] + b1[1]);
        let anti = half * (b0[1] - b1[0]);
        let (dif, sym) = (half * (b0[0] - b1[1]), half * (b0[1] + b1[0]));
        let dif2 = dif * t.c2 - sym * t.s2;
        let sym2 = dif * t.s2 + sym * t.c2;
        let [b02, b12, _] = t.apply([b0[2], b1[2], zero]);
        let b = [
            [mean + dif2, sym2 + anti, b02],
            [sym2 - anti, mean - dif2, b12],
            [zero; 3],
        ];
        let a = [axx, ayy, zero, axy, zero, zero];
        let c = t.sym(&self.c);
        let mut out = Inertia {
            a: g.turn.sym(&a),
            b: g.turn.rows(&b),
            c: g.turn.sym(&c),
        };
        if g.shifted {
            out.translate(g.a, g.d);
        }
        out
    }
}

impl<S: Lane> Inertia<S> {
    /// Moves the reference point from `p = (a, 0, d)` to the origin:
    /// `A' = A + Z + Zᵀ − p× C p×` with `Z = p× Bᵀ`, `B' = B + p× C`.
    #[inline(always)]
    fn translate(&mut self, a: S, d: S) {
        let [c_xx, c_yy, c_zz, c_xy, c_xz, c_yz] = self.c;
        let rows_c = [[c_xx, c_xy, c_xz], [c_xy, c_yy, c_yz], [c_xz, c_yz, c_zz]];
        // W = p× C by rows: p× = [[0, −d, 0], [d, 0, −a], [0, a, 0]].
        let w = [
            scale(rows_c[1], -d),
            sub(scale(rows_c[0], d), scale(rows_c[2], a)),
            scale(rows_c[1], a),
        ];
        let [b0, b1, b2] = self.b;
        // Z = p× Bᵀ by rows (the rows of Bᵀ are B's columns).
        let col = |k: usize| [b0[k], b1[k], b2[k]];
        let two = S::splat(2.0);
        let z = [
            scale(col(1), -d),
            sub(scale(col(0), d), scale(col(2), a)),
            scale(col(1), a),
        ];
        // W p× (symmetric): (W p×)_{k,0} = d W_{k,1},
        // (W p×)_{k,1} = −d W_{k,0} + a W_{k,2}, (W p×)_{k,2} = −a W_{k,1}.
        let wp_xx = d * w[0][1];
        let wp_yy = a * w[1][2] - d * w[1][0];
        let wp_zz = -a * w[2][1];
        let wp_xy = a * w[0][2] - d * w[0][0];
        let wp_xz = -a * w[0][1];
        let wp_yz = -a * w[1][1];
        let [xx, yy, zz, xy, xz, yz] = self.a;
        self.a = [
            xx + two * z[0][0] - wp_xx,
            yy + two * z[1][1] - wp_yy,
            zz + two * z[2][2] - wp_zz,
            xy + z[0][1] + z[1][0] - wp_xy,
            xz + z[0][2] + z[2][0] - wp_xz,
            yz + z[1][2] + z[2][1] - wp_yz,
        ];
        self.b = [add(b0, w[0]), add(b1, w[1]), add(b2, w[2])];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spatial inertia as a 6 × 6 matrix.
    fn full(i: &Inertia) -> [[f64; 6]; 6] {
        let s = |m: &Sym3| {
            let [xx, yy, zz, xy, xz, yz] = *m;
            [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
        };
        let (a, c) = (s(&i.a), s(&i.c));
        let mut out = [[0.0; 6]; 6];
        for r in 0..3 {
            for k in 0..3 {
                out[r][k] = a[r][k];
                out[r][k + 3] = i.b[r][k];
                out[r + 3][k] = i.b[k][r];
                out[r + 3][k + 3] = c[r][k];
            }
        }
        out
    }

    fn apply(m: &[[f64; 6]; 6], v: &Spatial) -> Spatial {
        let x = [v.ang[0], v.ang[1], v.ang[2], v.lin[0], v.lin[1], v.lin[2]];
        let y: [f64; 6] = core::array::from_fn(|r| (0..6).map(|k| m[r][k] * x[k]).sum());
        Spatial {
            ang: [y[0], y[1], y[2]],
            lin: [y[3], y[4], y[5]],
        }
    }

    #[test]
    fn moving_an_inertia_to_the_parent_keeps_the_power_of_every_motion() {
        // (X m)ᵀ I (X m) = mᵀ (Xᵀ I X) m for every motion m of the parent:
        // the inertia's transform agrees with the motion transform, for
        // every turn, with and without a translation.
        let body = Rigid::new(
            1.3,
            [0.02, -0.05, 0.11],
            &[0.03, 0.02, 0.025, 0.001, -0.002, 0.003],
        );
        let (_, _, passed) = body.inertia().split().unwrap();
        let t = Trig::of(0.7);
        let motions = [
            Spatial {
                ang: [0.3, -1.1, 0.4],
                lin: [0.2, 0.5, -0.9],
            },
            Spatial {
                ang: [-0.6, 0.2, 1.3],
                lin: [1.0, -0.4, 0.1],
            },
        ];
        for turn in [Turn::Zero, Turn::Plus, Turn::Minus] {
            for (a, d) in [(0.0, 0.0), (0.045, 0.55), (-0.045, 0.0)] {
                let g = Geom {
                    a,
                    d,
                    turn,
                    shifted: a != 0.0 || d != 0.0,
                };
                let parent = full(&passed.in_parent(&g, &t));
                let child = full(&Inertia {
                    a: [passed.a[0], passed.a[1], 0.0, passed.a[2], 0.0, 0.0],
                    b: [passed.b[0], passed.b[1], [0.0; 3]],
                    c: passed.c,
                });
                for m in &motions {
                    for n in &motions {
                        let (xm, xn) = (g.motion_in(&t, m), g.motion_in(&t, n));
                        let there = xn.dot(&apply(&child, &xm));
                        let here = n.dot(&apply(&parent, m));
                        assert!((there - here).abs() < 1e-14, "{turn:?} {a} {d}");
                        // And forces move as the dual of motions.
                        let f = apply(&child, &xm);
                        let power = xn.dot(&f);
                        assert!((n.dot(&g.force_out(&t, &f)) - power).abs() < 1e-14);
                    }
                }
            }
        }
    }

    #[test]
    fn the_turns_are_the_rotations_about_x() {
        for (turn, alpha) in [
            (Turn::Zero, 0.0f64),
            (Turn::Plus, core::f64::consts::FRAC_PI_2),
            (Turn::Minus, -core::f64::consts::FRAC_PI_2),
        ] {
            assert_eq!(Turn::of(alpha), Some(turn));
            let v = [0.3, -0.7, 1.9];
            let (s, c) = (libm::sin(alpha), libm::cos(alpha));
            let rx = [v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]];
            let got = turn.apply(v);
            assert!((0..3).all(|k| (got[k] - rx[k]).abs() < 1e-15));
            assert_eq!(turn.undo(turn.apply(v)), v);
        }
        assert_eq!(Turn::of(0.3), None);
    }
}
