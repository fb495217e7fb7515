//! The parameters a learner adapts, as a vector `θ`, and their per-tick features.
//!
//! A [`ParamSpace`] picks parameters of a base policy by kind (shape weights,
//! goals, amplitudes, coupling gains `κ` and `δ`, or a combination; the thesis
//! adapts `w`, `g`, `a` in §3.2 and `κ`, `δ` in §4.5). Everything else stays
//! as in the base policy. For each selected parameter and control tick it
//! gives, from the core's own canonical system and kernels:
//! - the *activation* that PoWER weights its update with: the normalized
//!   shape kernel `ψ_i(z_t)` for a weight, the coupling kernel `ψ̂_j(z_t)` for a
//!   gain, 1 for a goal or amplitude;
//! - the *feature* `φ(t)` of the action-space learners: the forcing term is
//!   `f_k = Σ_i z_t ψ_i(z_t) w_ki + ε`, so a weight's feature is `z_t ψ_i(z_t)`.
//!
//! A space made [`ParamSpace::through`] a [`GainMap`] learns a joint-space
//! policy's coupling gains as Cartesian same-axis gains instead, each moving
//! several of the policy's gains ([`super::gain_map`]).

use std::ops::Range;

use firmware_core::basis::Basis;
use firmware_core::canonical::CanonicalSystem;
use firmware_core::{HostParams, ParamIndex, ParamKind, HOST_KERNELS};
use serde::{Deserialize, Serialize};

use super::bookkeeping::Noise;
use super::gain_map::{unit_gain, GainMap, MappedGain, SpaceError};
use crate::policy::{PolicyFile, PolicyFileError};

/// Which kinds of parameters are learned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ParamKindSet {
    /// Shape weights `w`.
    pub weights: bool,
    /// Goals `g`.
    pub goals: bool,
    /// Amplitude modifiers `a`.
    pub amplitudes: bool,
    /// Position coupling gains `κ`.
    pub kappa: bool,
    /// Velocity coupling gains `δ`.
    pub delta: bool,
    /// Of the coupling gains, only those from an external dimension to the
    /// dof of the same index (x→x, y→y, z→z: a Cartesian policy whose
    /// external variable is in the same axes as its dofs).
    #[serde(default)]
    pub diagonal: bool,
    /// Explore the coupling gains in the units of the cup acceleration they
    /// cause (see [`ParamSpace::unit`]) rather than in raw gain units.
    #[serde(default)]
    pub physical_units: bool,
}

/// The time that makes a velocity deviation weigh like a position one in
/// [`ParamSpace::unit`]: `σ` of a velocity gain is `σ · 0.2 s`, about
/// `√(l/g)` of the 40 cm ball-in-a-cup string, whose swing is what the
/// coupling has to cancel.
pub const VELOCITY_GAIN_TIME: f64 = 0.2;

impl ParamKindSet {
    /// Shape weights only.
    pub const WEIGHTS: Self = Self {
        weights: true,
        goals: false,
        amplitudes: false,
        kappa: false,
        delta: false,
        diagonal: false,
        physical_units: false,
    };

    /// Parses a comma-separated list of `weights`, `goals`, `amplitudes`,
    /// `kappa`, `delta`, `coupling` (both gains), `diagonal` (of the gains
    /// only x→x, y→y, z→z) and `physical` (explore gains in acceleration units).
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut set = Self {
            weights: false,
            goals: false,
            amplitudes: false,
            kappa: false,
            delta: false,
            diagonal: false,
            physical_units: false,
        };
        for word in text.split(',').map(str::trim).filter(|w| !w.is_empty()) {
            match word {
                "weights" | "w" => set.weights = true,
                "goals" | "goal" | "g" => set.goals = true,
                "amplitudes" | "amplitude" | "a" => set.amplitudes = true,
                "kappa" => set.kappa = true,
                "delta" => set.delta = true,
                "coupling" => {
                    set.kappa = true;
                    set.delta = true;
                }
                "diagonal" => set.diagonal = true,
                "physical" => set.physical_units = true,
                other => {
                    return Err(format!(
                        "unknown parameter kind `{other}` (use weights, goals, amplitudes, kappa, delta, coupling, diagonal, physical)"
                    ))
                }
            }
        }
        Ok(set)
    }

    fn contains(&self, index: &ParamIndex) -> bool {
        let off_diagonal = self.diagonal && index.ext != index.dof;
        match index.kind {
            ParamKind::Weight => self.weights,
            ParamKind::Goal => self.goals,
            ParamKind::Amplitude => self.amplitudes,
            ParamKind::Kappa => self.kappa && !off_diagonal,
            ParamKind::Delta => self.delta && !off_diagonal,
            _ => false,
        }
    }
}

/// The learned parameters of a base policy.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParamSpace {
    base: PolicyFile,
    /// Canonical positions (see `firmware_core::PolicyParams::param_index`).
    selected: Vec<usize>,
    kinds: ParamKindSet,
    /// The coupling gains learned through a [`GainMap`], after `selected`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    mapped: Vec<MappedGain>,
    #[serde(skip)]
    cache: Option<Features>,
    /// `base` in the core's layout, made once (not once per candidate).
    #[serde(skip)]
    base_params: std::sync::OnceLock<HostParams>,
}

#[derive(Debug, Clone)]
struct Features {
    ticks: usize,
    /// `activation[i][t]`.
    activation: Vec<Vec<f64>>,
    /// `feature[i][t]`.
    feature: Vec<Vec<f64>>,
    /// `Σ_t activation[i][t]`, summed in tick order once: PoWER's weight of
    /// a rollout with returns `exp(R)` (the same for every rollout).
    activation_sum: Vec<f64>,
    /// The ticks from the first to the last where `activation[i]` is not
    /// zero: a kernel is active over a short part of the movement only.
    support: Vec<Range<usize>>,
}

impl PartialEq for ParamSpace {
    fn eq(&self, other: &Self) -> bool {
        self.base == other.base
            && self.selected == other.selected
            && self.kinds == other.kinds
            && self.mapped == other.mapped
    }
}

impl ParamSpace {
    /// The parameters of `base` of the kinds in `kinds`.
    pub fn new(base: &PolicyFile, kinds: ParamKindSet) -> Result<Self, PolicyFileError> {
        let params = base.to_params()?;
        let count = HostParams::param_count(&params.shape);
        let selected = (0..count)
            .filter(|&n| {
                HostParams::param_index(&params.shape, n).is_some_and(|i| kinds.contains(&i))
            })
            .collect();
        Ok(Self {
            base: base.clone(),
            selected,
            kinds,
            mapped: Vec::new(),
            cache: None,
            base_params: params.into(),
        })
    }

    /// The parameters of `base` of the kinds in `kinds`, but the coupling
    /// gains (`kappa`, `delta`) learned through `map`: per axis of the
    /// external variable, coupling kernel and kind, one Cartesian gain in
    /// the units of the cup acceleration it causes, added to the base's
    /// gains along the map ([`super::gain_map`]). `diagonal` and
    /// `physical_units` do not apply to them. Its `θ` starts at zero.
    pub fn through(
        base: &PolicyFile,
        kinds: ParamKindSet,
        map: &GainMap,
    ) -> Result<Self, SpaceError> {
        let mapped = map.gains(base, kinds.kappa, kinds.delta)?;
        let others = ParamKindSet {
            kappa: false,
            delta: false,
            ..kinds
        };
        let mut space = Self::new(base, others)?;
        space.kinds = kinds;
        space.mapped = mapped;
        Ok(space)
    }

    /// [`ParamSpace::through`] `map` if there is one, else [`ParamSpace::new`].
    pub fn of(
        base: &PolicyFile,
        kinds: ParamKindSet,
        map: Option<&GainMap>,
    ) -> Result<Self, SpaceError> {
        match map {
            Some(map) => Self::through(base, kinds, map),
            None => Ok(Self::new(base, kinds)?),
        }
    }

    /// Number of learned parameters.
    pub fn len(&self) -> usize {
        self.selected.len() + self.mapped.len()
    }

    /// Whether nothing is learned.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The mapped gain that is learned parameter `i`, if it is one.
    fn mapped(&self, i: usize) -> Option<&MappedGain> {
        self.mapped.get(i.checked_sub(self.selected.len())?)
    }

    /// Whether only shape weights are learned.
    pub fn weights_only(&self) -> bool {
        self.kinds == ParamKindSet::WEIGHTS && self.mapped.is_empty()
    }

    /// The base policy.
    pub fn base(&self) -> &PolicyFile {
        &self.base
    }

    /// The base policy in the core's layout (made again after a checkpoint
    /// is read, from the file it was checked against when it was made).
    fn base_params(&self) -> &HostParams {
        self.base_params.get_or_init(|| {
            self.base
                .to_params()
                .unwrap_or_else(|_| unreachable_params())
        })
    }

    /// Where the `i`-th learned parameter sits (a gain learned through a
    /// [`GainMap`]: its kind and kernel, with its axis as its dof).
    pub fn index(&self, i: usize) -> ParamIndex {
        if let Some(gain) = self.mapped(i) {
            return gain.index();
        }
        let shape = self.base.shape().unwrap_or(firmware_core::PolicyShape {
            dofs: 0,
            kernels: 0,
            coupling_kernels: 0,
            ext_dims: 0,
        });
        let n = self.selected.get(i).copied().unwrap_or(usize::MAX);
        HostParams::param_index(&shape, n).unwrap_or(ParamIndex {
            kind: ParamKind::Start,
            dof: 0,
            kernel: 0,
            ext: 0,
        })
    }

    /// The unit exploration of parameter `i` is measured in: 1, except for
    /// coupling gains with [`ParamKindSet::physical_units`]. The coupling term
    /// reaches dof `k`'s acceleration as `τ² s_k f` (eq. 3.3 with 3.13,
    /// `s_k = g_k − q⁰_k + a_k`), so a gain `κ = 1/(τ² s_k)` accelerates by
    /// 1 m/s² per metre of deviation whatever the dof's scale; a velocity gain's
    /// unit is that times [`VELOCITY_GAIN_TIME`]. One σ then explores every dof
    /// alike, where in raw units a dof with a large `s` would get most of it.
    /// PoWER, PI^BB and FDG scale their exploration by it; CMA-ES adapts its
    /// own covariance and does not.
    ///
    /// A gain learned through a [`GainMap`] is in those units already: its
    /// unit is 1, or [`VELOCITY_GAIN_TIME`] for a velocity gain.
    pub fn unit(&self, i: usize) -> f64 {
        if let Some(gain) = self.mapped(i) {
            return if gain.velocity {
                VELOCITY_GAIN_TIME
            } else {
                1.0
            };
        }
        let index = self.index(i);
        let velocity = match index.kind {
            ParamKind::Kappa => false,
            ParamKind::Delta => true,
            _ => return 1.0,
        };
        if !self.kinds.physical_units {
            return 1.0;
        }
        let Some(unit) = unit_gain(&self.base, usize::from(index.dof)) else {
            return 1.0;
        };
        let unit = unit.abs();
        if velocity {
            unit * VELOCITY_GAIN_TIME
        } else {
            unit
        }
    }

    /// [`ParamSpace::unit`] of every learned parameter, in order.
    pub fn units(&self) -> Vec<f64> {
        (0..self.len()).map(|i| self.unit(i)).collect()
    }

    /// `θ` of the base policy (zero for the gains learned through a
    /// [`GainMap`], which add to the base's).
    pub fn initial(&self) -> Vec<f64> {
        let params = self.base_params();
        let own =
            (0..self.selected.len()).map(|i| params.get(self.index(i)).map_or(0.0, f64::from));
        own.chain(self.mapped.iter().map(|_| 0.0)).collect()
    }

    /// The base policy with `θ` in place (entries of `θ` past the
    /// space's parameters are ignored; missing ones keep the base's value).
    pub fn params(&self, theta: &[f64]) -> HostParams {
        let mut params = self.base_params().clone();
        self.write_params(theta, &mut params);
        params
    }

    /// Writes `θ` into `params`, a policy of this space's base (as
    /// [`ParamSpace::params`] made it, with any `θ`): it is then
    /// `self.params(theta)`, having written only the learned entries (a
    /// `θ` shorter than the space leaves the rest at the base's values, as
    /// `params` does).
    pub fn write_params(&self, theta: &[f64], params: &mut HostParams) {
        let own = self.selected.len();
        for (m, gain) in self.mapped.iter().enumerate() {
            let g = theta.get(own + m).copied().unwrap_or(0.0);
            for &(dof, kernel, coefficient) in &gain.slots {
                let index = gain.slot_index(dof, kernel);
                let Some(base) = self.base_params().get(index) else {
                    continue;
                };
                if let Some(slot) = params.get_mut(index) {
                    *slot = (f64::from(base) + g * coefficient) as f32;
                }
            }
        }
        for i in 0..own {
            let index = self.index(i);
            let value = match theta.get(i) {
                Some(&v) => v as f32,
                None => match self.base_params().get(index) {
                    Some(v) => v,
                    None => continue,
                },
            };
            if let Some(slot) = params.get_mut(index) {
                *slot = value;
            }
        }
    }

    /// The policy file of `θ`.
    pub fn policy_file(&self, theta: &[f64]) -> PolicyFile {
        let names: Vec<String> = self.base.dofs.iter().map(|d| d.name.clone()).collect();
        let ext: Vec<String> = self.base.external.iter().map(|d| d.name.clone()).collect();
        PolicyFile::from_params(&self.params(theta), &names, &ext)
    }

    /// Number of dofs of the policy.
    pub fn dofs(&self) -> usize {
        self.base.dofs.len()
    }

    fn features(&mut self, ticks: usize) -> &Features {
        if self.cache.as_ref().map(|c| c.ticks) != Some(ticks) {
            self.cache = Some(self.compute(ticks));
        }
        self.cache.get_or_insert_with(|| Features {
            ticks,
            activation: Vec::new(),
            feature: Vec::new(),
            activation_sum: Vec::new(),
            support: Vec::new(),
        })
    }

    fn compute(&self, ticks: usize) -> Features {
        let c = self.base.constants;
        let basis = Basis::<HOST_KERNELS>::new(usize::from(self.base.kernels), c.alpha_z);
        let coupling = Basis::<32>::new(usize::from(self.base.coupling_kernels), c.alpha_z);
        let mut canonical = CanonicalSystem::new();
        let mut psi = [0.0f32; HOST_KERNELS];
        let mut psi_c = [0.0f32; 32];
        let n = self.len();
        // Not `vec![Vec::with_capacity(ticks); n]`: its clones have no capacity.
        let mut activation: Vec<Vec<f64>> = (0..n).map(|_| Vec::with_capacity(ticks)).collect();
        let mut feature: Vec<Vec<f64>> = (0..n).map(|_| Vec::with_capacity(ticks)).collect();
        let indices: Vec<ParamIndex> = (0..n).map(|i| self.index(i)).collect();
        // A gain learned through a map is weighted by the activations of
        // every coupling kernel it spans.
        let spans: Vec<Option<Vec<usize>>> = (0..n)
            .map(|i| {
                self.mapped(i)
                    .map(|g| g.kernels().map(usize::from).collect())
            })
            .collect();
        for _ in 0..ticks {
            let z = canonical.phase();
            basis.activations(z, &mut psi);
            if !coupling.is_empty() {
                coupling.activations(z, &mut psi_c);
            }
            for (i, (idx, span)) in indices.iter().zip(&spans).enumerate() {
                let k = usize::from(idx.kernel);
                let coupling_activation =
                    |k: usize| f64::from(psi_c.get(k).copied().unwrap_or(0.0));
                let (a, f) = match idx.kind {
                    ParamKind::Kappa | ParamKind::Delta if span.is_some() => {
                        let kernels = span.iter().flatten();
                        (kernels.map(|&k| coupling_activation(k)).sum(), 0.0)
                    }
                    ParamKind::Weight => {
                        let p = f64::from(psi.get(k).copied().unwrap_or(0.0));
                        (p, f64::from(z) * p)
                    }
                    ParamKind::Kappa | ParamKind::Delta => (coupling_activation(k), 0.0),
                    _ => (1.0, 0.0),
                };
                activation[i].push(a);
                feature[i].push(f);
            }
            canonical.step(c.dt * c.tau, c.alpha_z);
        }
        let activation_sum = activation.iter().map(|a| a.iter().sum()).collect();
        let support = activation
            .iter()
            .map(|a| {
                let first = a.iter().position(|&v| v != 0.0).unwrap_or(0);
                let end = a.iter().rposition(|&v| v != 0.0).map_or(0, |last| last + 1);
                first.min(end)..end
            })
            .collect();
        Features {
            ticks,
            activation,
            feature,
            activation_sum,
            support,
        }
    }

    /// PoWER's weighting of parameter `i` at every tick of a rollout of `ticks` ticks.
    pub fn activations(&mut self, ticks: usize) -> &[Vec<f64>] {
        &self.features(ticks).activation
    }

    /// `Σ_t aᵢ(t) q(t)` per parameter `i` over the `q.len()` ticks, with
    /// the bits of the plain sum in tick order (`Iterator::sum` of the
    /// products) but computed over the ticks where `aᵢ` is not zero only
    /// (`sums_on_supports`).
    pub fn activation_weighted_sums(&mut self, q: &[f64]) -> Vec<f64> {
        let mut sums = Vec::new();
        self.activation_weighted_sums_into(q, &mut sums);
        sums
    }

    /// [`ParamSpace::activation_weighted_sums`] written over `sums`, in the
    /// storage it has.
    pub fn activation_weighted_sums_into(&mut self, q: &[f64], sums: &mut Vec<f64>) {
        let ticks = q.len();
        let finite = q.iter().all(|v| v.is_finite());
        let features = self.features(ticks);
        let q = Column {
            values: q,
            stride: 1,
            offset: 0,
        };
        sums.clear();
        let terms = features
            .activation
            .iter()
            .zip(&features.support)
            .map(|(a, support)| Term {
                a,
                x: Some(q),
                support,
            });
        sums_on_supports(terms, ticks, finite, sums);
    }

    /// `Σ_t φᵢ(t) εₖ(t)` per parameter `i` of dof `k = dof_of[i]`, over the
    /// ticks of `eps`: the eligibility numerators of the action-space
    /// learners, with the bits of the plain sum in tick order but computed
    /// over the ticks where the kernel is active only (`sums_on_supports`).
    pub fn feature_noise_sums(&mut self, eps: &Noise, dof_of: &[usize]) -> Vec<f64> {
        let mut sums = Vec::new();
        self.feature_noise_sums_into(eps, dof_of, &mut sums);
        sums
    }

    /// [`ParamSpace::feature_noise_sums`] written over `sums`, in the
    /// storage it has.
    pub fn feature_noise_sums_into(&mut self, eps: &Noise, dof_of: &[usize], sums: &mut Vec<f64>) {
        let ticks = eps.len();
        let finite = eps.all_finite();
        let features = self.features(ticks);
        sums.clear();
        let terms = features
            .feature
            .iter()
            .zip(&features.support)
            .zip(dof_of)
            .map(|((a, support), &k)| Term {
                a,
                x: eps.column(k).map(|(values, stride)| Column {
                    values,
                    stride,
                    offset: k,
                }),
                support,
            });
        sums_on_supports(terms, ticks, finite, sums);
    }

    /// `Σ_t` of [`ParamSpace::activations`] per parameter, in tick order.
    pub fn activation_sums(&mut self, ticks: usize) -> &[f64] {
        &self.features(ticks).activation_sum
    }

    /// The action-space feature `φ_i(t)` at every tick.
    pub fn action_features(&mut self, ticks: usize) -> &[Vec<f64>] {
        &self.features(ticks).feature
    }
}

/// `Iterator::sum` of `f64` folds from `−0.0`, so an empty sum is `−0.0`.
const SUM_START: f64 = -0.0;

/// One parameter's `Σ_t a(t) x(t)`: `x` is `None` for a dof without noise,
/// where every product is `a · 0.0`.
struct Term<'a> {
    a: &'a [f64],
    x: Option<Column<'a>>,
    support: &'a Range<usize>,
}

/// Each term's `Σ_t a(t) x(t)` over `0..ticks` appended to `sums`, in
/// order, with the bits of the plain sum (`Iterator::sum` of the products
/// in tick order), but computed over the term's support only: `a` is
/// `+0.0` outside it, so there, with every `x(t)` finite (`finite`), each
/// product is `±0.0` ([`OnSupport::finish`] says why the bits agree).
///
/// The sums run four at a time: each is a chain of dependent additions,
/// so four chains side by side keep the adder busy, and each still adds
/// its own products in tick order.
fn sums_on_supports<'a>(
    terms: impl Iterator<Item = Term<'a>>,
    ticks: usize,
    finite: bool,
    sums: &mut Vec<f64>,
) {
    let mut group = [Lane::EMPTY; LANES];
    let mut filled = 0;
    for term in terms {
        let lane = term.x.and_then(|x| {
            on_support(term.a, x, term.support, ticks, finite).map(|on| Lane {
                on,
                x,
                support: term.support,
            })
        });
        match lane {
            Some(lane) => {
                group[filled] = lane;
                filled += 1;
                if filled == LANES {
                    sum_group(&group, ticks, sums);
                    filled = 0;
                }
            }
            // A sum off the fast path keeps its place in `sums`: the group
            // before it is summed first.
            None => {
                sum_group(&group[..filled], ticks, sums);
                filled = 0;
                sums.push(match term.x {
                    Some(x) => plain_sum(term.a, x, ticks),
                    None => term.a.iter().take(ticks).map(|p| p * 0.0).sum(),
                });
            }
        }
    }
    sum_group(&group[..filled], ticks, sums);
}

/// How many sums [`sums_on_supports`] runs side by side.
const LANES: usize = 4;

/// A sum on the fast path, with what its sign needs where it is zero.
#[derive(Clone, Copy)]
struct Lane<'a> {
    on: OnSupport<'a>,
    x: Column<'a>,
    support: &'a Range<usize>,
}

impl Lane<'_> {
    /// A place in a group not filled yet.
    const EMPTY: Lane<'static> = Lane {
        on: OnSupport {
            a: &[],
            x: &[],
            stride: 1,
        },
        x: Column {
            values: &[],
            stride: 1,
            offset: 0,
        },
        support: &(0..0),
    };
}

/// The group's sums appended to `sums`, in the group's order.
///
/// The sums are aligned at their ends: a kernel's support runs to the
/// movement's end, so the longest sum runs alone until the next longest
/// joins it, and so on, and the last stretch runs all of them.
fn sum_group(lanes: &[Lane<'_>], ticks: usize, sums: &mut Vec<f64>) {
    let longest = lanes.iter().map(|l| l.on.a.len()).max().unwrap_or(0);
    // Longest first; a lane joins once the steps left equal its length.
    let mut order: [usize; LANES] = std::array::from_fn(|m| m);
    let order = &mut order[..lanes.len().min(LANES)];
    order.sort_unstable_by_key(|&m| (std::cmp::Reverse(lanes[m].on.a.len()), m));
    let mut acc = [SUM_START; LANES];
    let mut done = 0;
    for joined in 1..=order.len() {
        let until = order
            .get(joined)
            .map_or(longest, |&m| longest - lanes[m].on.a.len());
        let chain = Chain {
            lanes,
            order: &order[..joined],
            from: done,
            longest,
        };
        match joined {
            1 => chain.run::<1>(until - done, &mut acc),
            2 => chain.run::<2>(until - done, &mut acc),
            3 => chain.run::<3>(until - done, &mut acc),
            _ => chain.run::<4>(until - done, &mut acc),
        }
        done = until;
    }
    for (lane, acc) in lanes.iter().zip(acc) {
        sums.push(lane.on.finish(acc, lane.x, lane.support, ticks));
    }
}

/// One stretch of [`sum_group`]: the lanes `order` carried on from `from`
/// steps after the longest lane's start.
struct Chain<'g, 'a> {
    lanes: &'g [Lane<'a>],
    order: &'g [usize],
    from: usize,
    longest: usize,
}

impl Chain<'_, '_> {
    /// `steps` more products added to each of the `M` lanes' sums in `acc`
    /// (indexed by the lanes' places in the group).
    fn run<const M: usize>(&self, steps: usize, acc: &mut [f64; LANES]) {
        let on: [&OnSupport<'_>; M] = std::array::from_fn(|m| &self.lanes[self.order[m]].on);
        let first: [usize; M] = std::array::from_fn(|m| self.from + on[m].a.len() - self.longest);
        let mut sum: [f64; M] = std::array::from_fn(|m| acc[self.order[m]]);
        for k in 0..steps {
            for m in 0..M {
                sum[m] += on[m].product(first[m] + k);
            }
        }
        for (m, sum) in sum.into_iter().enumerate() {
            acc[self.order[m]] = sum;
        }
    }
}

/// The plain sum in tick order, `x` and `a` read as `0.0` past their ends.
fn plain_sum(a: &[f64], x: Column<'_>, ticks: usize) -> f64 {
    (0..ticks)
        .map(|t| a.get(t).copied().unwrap_or(0.0) * x.get(t))
        .sum()
}

/// A sum that may be taken over its support: `a` and `x` over the
/// support only.
#[derive(Clone, Copy)]
struct OnSupport<'a> {
    a: &'a [f64],
    x: &'a [f64],
    stride: usize,
}

/// The support's slices of `a` and `x`, or `None` where only the plain sum
/// has the right bits (a non-finite `x`) or the support does not fit.
fn on_support<'a>(
    a: &'a [f64],
    x: Column<'a>,
    support: &Range<usize>,
    ticks: usize,
    finite: bool,
) -> Option<OnSupport<'a>> {
    if !finite || support.end > ticks || x.values.len() < ticks * x.stride || x.stride == 0 {
        return None;
    }
    let a = a.get(support.clone())?;
    let x_in = match a.len() {
        0 => &[][..],
        // The support's last value sits `(len − 1) · stride` past its first.
        len => {
            let first = support.start * x.stride + x.offset;
            x.values.get(first..=first + (len - 1) * x.stride)?
        }
    };
    Some(OnSupport {
        a,
        x: x_in,
        stride: x.stride,
    })
}

impl OnSupport<'_> {
    /// The support's `k`-th product.
    #[inline(always)]
    fn product(&self, k: usize) -> f64 {
        self.a[k] * self.x[k * self.stride]
    }

    /// The sum of the support's products, with its sign where it is zero.
    ///
    /// Why the bits agree with the plain sum: from the first non-zero
    /// product on, a sum does not depend on which zero it started from,
    /// and adding `±0.0` to a non-zero sum leaves it as it is. So a
    /// non-zero sum over the support is the plain sum. A zero sum is
    /// `−0.0` only if it started at `−0.0` and every product was `−0.0`
    /// (round to nearest gives `+0.0` for `x + (−x)` and for
    /// `+0.0 + −0.0`); over the support that is known from the support's
    /// sum, outside it from the sign of `x`, as `a` is `+0.0` there.
    fn finish(&self, sum: f64, x: Column<'_>, support: &Range<usize>, ticks: usize) -> f64 {
        if sum != 0.0 {
            return sum;
        }
        let outside = (0..support.start).chain(support.end..ticks);
        if sum.is_sign_negative() && outside.clone().all(|t| x.get(t).is_sign_negative()) {
            -0.0
        } else {
            0.0
        }
    }
}

/// A column of a row-major table: `x(t) = values[t · stride + offset]`,
/// `0.0` past the end (a tick of noise per row, a dof per column).
#[derive(Clone, Copy)]
struct Column<'a> {
    values: &'a [f64],
    stride: usize,
    offset: usize,
}

impl Column<'_> {
    fn get(&self, t: usize) -> f64 {
        self.values
            .get(t * self.stride + self.offset)
            .copied()
            .unwrap_or(0.0)
    }
}

/// Parameters of a space whose base was validated at construction cannot fail
/// to convert; this is the value a corrupted deserialised space falls back to.
fn unreachable_params() -> HostParams {
    HostParams::zeroed(
        firmware_core::PolicyShape {
            dofs: 0,
            kernels: 0,
            coupling_kernels: 0,
            ext_dims: 0,
        },
        firmware_core::default_constants(1.0),
    )
}
