//! The closed loop: the deployed core (`firmware-core`) driving a simulated
//! plant, one 2 ms tick at a time.
//!
//! Every tick the runner shows the core what the vision model sees, takes the
//! core's command (desired position, velocity, acceleration per dof), steps the
//! plant by semi-implicit Euler (eq. 4.13) and records the step's reward.
//! Buffers are sized once from the duration; the tick loop does not allocate
//! unless a trace is recorded. A rollout is a function of the policy, the
//! task and [`RolloutOptions`]: the same seed gives the same bits.
//!
//! Exploration for learners: parameter-space exploration runs perturbed
//! parameters (just another policy); per-step action exploration is
//! [`RolloutOptions::exploration`], noise the core itself draws from a seed
//! (see `firmware_core::exploration`), which a trainer can replay exactly.

use firmware_core::{
    Exploration, HostPolicy, Observation, PhaseEntry, PhaseTable, TickOutput, HOST_DOFS,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::task::{ExternalState, Outcome, Plant, RewardTransform, Task};

pub use crate::task::DT;

/// How the perceived external variable reaches the core, after the thesis's
/// 200 Hz vision (§4.4): sampled at `rate_hz`, each sample available
/// `latency` seconds after it was taken and held until the next one, with
/// optional Gaussian noise drawn once per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisionModel {
    /// Samples per second.
    pub rate_hz: f64,
    /// Delay from a sample's time to its availability, seconds.
    pub latency: f64,
    /// Standard deviation of position noise, metres.
    pub position_noise: f64,
    /// Standard deviation of velocity noise, m/s.
    pub velocity_noise: f64,
}

impl VisionModel {
    /// The default camera with its samples `latency` seconds late.
    pub fn late(latency: f64) -> Self {
        Self {
            latency,
            ..Self::default()
        }
    }
}

impl Default for VisionModel {
    /// 200 Hz as in the thesis, no latency, no noise.
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            latency: 0.0,
            position_noise: 0.0,
            velocity_noise: 0.0,
        }
    }
}

/// Everything that makes one rollout what it is, besides policy and task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutOptions {
    /// Seed of the initial-state perturbation and of the vision noise.
    pub seed: u64,
    /// Multiple of the task's nominal initial-state perturbation (0: none).
    pub perturbation_scale: f64,
    /// Per-step exploration noise drawn by the core.
    pub exploration: Option<Exploration>,
    /// The vision model.
    pub vision: VisionModel,
    /// Record a trace of every tick (allocates per tick; for files and plots).
    pub record: bool,
}

impl Default for RolloutOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            perturbation_scale: 0.0,
            exploration: None,
            vision: VisionModel::default(),
            record: false,
        }
    }
}

/// Why a policy cannot run on a task.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RolloutError {
    /// The policy commands a different number of dofs than the task has.
    #[error("the policy has {policy} degrees of freedom, task `{task}` needs {expected}")]
    DofMismatch {
        /// The task.
        task: crate::task::TaskId,
        /// Dofs of the policy.
        policy: usize,
        /// Dofs of the task.
        expected: usize,
    },
    /// The policy is coupled to more external dimensions than the task perceives.
    #[error(
        "the policy couples to {policy} external dimensions, task `{task}` perceives {available}"
    )]
    ExternalMismatch {
        /// The task.
        task: crate::task::TaskId,
        /// External dims of the policy.
        policy: usize,
        /// External dims of the task.
        available: usize,
    },
    /// The exploration's σ is not finite and non-negative.
    #[error("exploration sigma {0} must be finite and non-negative")]
    InvalidExploration(f32),
}

/// Every tick of a rollout, for files and plots.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Column names: `t`, the commands, the plant state, the true external
    /// state (`ext0`…, then `ext0.vel`…, for tasks with one), `reward`.
    pub columns: Vec<String>,
    /// Rows, each `columns.len()` values.
    pub rows: Vec<Vec<f64>>,
}

impl Trace {
    /// The values of the column named `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.columns.iter().position(|n| n == name)?;
        Some(self.rows.iter().map(|r| r[c]).collect())
    }

    /// The largest and the RMS distance, m, between the cup of this trace
    /// and of `other` (columns `cup_x`, `cup_y`, `cup_z`), over the ticks
    /// both have; `None` without a cup or a tick. The ball-in-cup tracking
    /// error: a realistic rollout against the ideal one of the same policy
    /// and seed, whose cup moves exactly as commanded.
    pub fn cup_distance(&self, other: &Trace) -> Option<(f64, f64)> {
        let cup = |t: &Trace| -> Option<Vec<[f64; 3]>> {
            let [x, y, z] = ["cup_x", "cup_y", "cup_z"].map(|n| t.column(n));
            let (x, y, z) = (x?, y?, z?);
            Some((0..x.len()).map(|k| [x[k], y[k], z[k]]).collect())
        };
        let (a, b) = (cup(self)?, cup(other)?);
        let d: Vec<f64> = a
            .iter()
            .zip(&b)
            .map(|(p, q)| {
                let e = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
            })
            .collect();
        if d.is_empty() {
            return None;
        }
        let worst = d.iter().copied().fold(0.0, f64::max);
        let rms = (d.iter().map(|e| e * e).sum::<f64>() / d.len() as f64).sqrt();
        Some((worst, rms))
    }

    /// The trace as CSV with a header row.
    pub fn to_csv(&self) -> String {
        use std::fmt::Write as _;
        let mut out = self.columns.join(",");
        out.push('\n');
        for row in &self.rows {
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                let _ = write!(out, "{v}");
            }
            out.push('\n');
        }
        out
    }
}

/// What a rollout produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutResult {
    /// The reward of every step, as the task's equation gives it.
    pub rewards: Vec<f64>,
    /// How it ended.
    pub outcome: Outcome,
    /// How the task makes returns positive.
    pub transform: RewardTransform,
    /// Every tick, when asked for.
    pub trace: Option<Trace>,
    /// With [`RolloutOptions::exploration`]: the deviates the core added to
    /// each dof's forcing term, tick by tick (`ticks × dofs`, dof-innermost),
    /// the values a learner would otherwise replay from the seed.
    pub exploration_noise: Option<Vec<f32>>,
}

impl RolloutResult {
    /// `Σ r_t`, the return of the thesis's equation.
    pub fn raw_return(&self) -> f64 {
        self.rewards.iter().sum()
    }

    /// The return made positive as the task prescribes (what PoWER maximises).
    pub fn positive_return(&self) -> f64 {
        match self.transform {
            RewardTransform::None => self.raw_return(),
            RewardTransform::ExpOfReturn => libm::exp(self.raw_return()),
        }
    }
}

/// Turns the true external state into what the core sees.
pub(crate) struct Vision {
    model: VisionModel,
    rng: ChaCha8Rng,
    current: Option<(i64, Observation<6>)>,
}

impl Vision {
    pub(crate) fn new(model: VisionModel, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        Self {
            model,
            rng,
            current: None,
        }
    }

    /// Index of the sample the last observation came from.
    pub(crate) fn sample(&self) -> Option<i64> {
        self.current.map(|c| c.0)
    }

    /// The observation at `tick`, given the true external state of every tick so far.
    pub(crate) fn observe(
        &mut self,
        tick: usize,
        history: &[ExternalState],
        dims: usize,
    ) -> Option<&Observation<6>> {
        let t = tick as f64 * DT;
        // Index of the newest sample available now; the epsilon keeps sample
        // times that fall on a tick from flickering with rounding.
        let k = floor_to_i64((t - self.model.latency) * self.model.rate_hz + 1e-9);
        if k < 0 {
            return None;
        }
        if self.current.map(|c| c.0) != Some(k) {
            let sample_time = k as f64 / self.model.rate_hz;
            // A float's conversion to `usize` saturates at 0, so it is its
            // floor's for every value.
            let at = ((sample_time / DT + 1e-9) as usize).min(history.len().saturating_sub(1));
            let truth = history.get(at)?;
            let mut o = Observation::new([0.0; 6], [0.0; 6]);
            let noisy = self.model.position_noise > 0.0 || self.model.velocity_noise > 0.0;
            for e in 0..dims.min(3) {
                // Without noise nothing is drawn; `+ 0.0` keeps what adding
                // a zero draw did to a `−0.0`.
                let (p, v) = if noisy {
                    (
                        self.noise(self.model.position_noise),
                        self.noise(self.model.velocity_noise),
                    )
                } else {
                    (0.0, 0.0)
                };
                o.position[e] = (truth.position[e] + p) as f32;
                o.velocity[e] = (truth.velocity[e] + v) as f32;
            }
            self.current = Some((k, o));
        }
        // By reference: the core reads it where it is kept, rather than
        // from a copy made each tick.
        self.current.as_ref().map(|c| &c.1)
    }

    fn noise(&mut self, sigma: f64) -> f64 {
        match Normal::new(0.0, sigma) {
            Ok(n) if sigma > 0.0 => n.sample(&mut self.rng),
            _ => 0.0,
        }
    }
}

/// `x.floor() as i64`, exactly, for every `x` (NaN gives 0, out-of-range
/// values saturate), without the library call `floor` is on a baseline
/// x86-64: the conversion truncates toward zero, which is the floor but for
/// negative non-integers, one above it.
fn floor_to_i64(x: f64) -> i64 {
    let truncated = x as i64;
    if truncated as f64 > x {
        truncated.saturating_sub(1)
    } else {
        truncated
    }
}

/// A [`PhaseTable`] at the host capacity, kept between rollouts: built for
/// the first policy run through it and again only when a policy's bases or
/// phase differ or its movement is longer than the table
/// (`firmware_core::phase_table`). A trainer that runs
/// thousands of candidates of one shape then evaluates the kernels once,
/// not once per rollout, with the same results bit for bit.
#[derive(Debug, Clone, Default)]
pub struct PhaseCache {
    table: Option<HostPhaseTable>,
}

type HostPhaseTable = PhaseTable<Vec<f32>, Vec<PhaseEntry>>;

impl PhaseCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The table for `policy`'s movement of `ticks` ticks, built if the one
    /// held does not fit.
    fn table_for(&mut self, policy: &HostPolicy, ticks: usize) -> Option<&HostPhaseTable> {
        let fits = self
            .table
            .as_ref()
            .is_some_and(|t| policy.fits_phase_table(t) && t.ticks() >= ticks);
        if !fits {
            let values = vec![0.0; policy.phase_table_values(ticks)];
            self.table = policy
                .phase_table(vec![PhaseEntry::default(); ticks], values)
                .ok();
        }
        self.table.as_ref()
    }
}

/// Runs `policy` (from the start of its movement) on a fresh plant of `task`.
pub fn rollout(
    task: &dyn Task,
    policy: &mut HostPolicy,
    options: &RolloutOptions,
) -> Result<RolloutResult, RolloutError> {
    let mut buffers = RolloutBuffers::default();
    let ran = run(task, policy, None, options, &mut buffers)?;
    Ok(ran.into_result(buffers))
}

/// [`rollout`] with the kernels' activations replayed from `cache`: the
/// same result, bit for bit, for a fraction of the tick's cost when many
/// policies of one shape are run.
pub fn rollout_cached(
    task: &dyn Task,
    policy: &mut HostPolicy,
    cache: &mut PhaseCache,
    options: &RolloutOptions,
) -> Result<RolloutResult, RolloutError> {
    let mut buffers = RolloutBuffers::default();
    let ran = run(task, policy, Some(cache), options, &mut buffers)?;
    Ok(ran.into_result(buffers))
}

/// [`rollout_cached`] into `buffers`: the rewards and the exploration's
/// deviates are written over the buffers' last contents, in the capacity
/// they already have, so a loop that hands back the buffers of its last
/// rollout allocates nothing for them. The same values, bit for bit.
pub fn rollout_cached_into(
    task: &dyn Task,
    policy: &mut HostPolicy,
    cache: &mut PhaseCache,
    options: &RolloutOptions,
    buffers: &mut RolloutBuffers,
) -> Result<RolloutSummary, RolloutError> {
    run(task, policy, Some(cache), options, buffers)
}

/// What a rollout fills, tick by tick, and the plant it steps: kept from one
/// rollout to the next by [`rollout_cached_into`]'s caller.
#[derive(Default)]
pub struct RolloutBuffers {
    /// The reward of every step, as the task's equation gives it.
    pub rewards: Vec<f64>,
    /// With [`RolloutOptions::exploration`]: the deviates the core added to
    /// each dof's forcing term, tick by tick (`ticks × dofs`,
    /// dof-innermost); left empty otherwise.
    pub exploration_noise: Vec<f32>,
    /// The true external state of every tick, which the vision samples.
    external: Vec<ExternalState>,
    /// An open-loop rollout's commands, every tick's before the plant's
    /// first step (`ticks × dofs`, dof-innermost).
    commands: Vec<firmware_core::DesiredState>,
    /// The last rollout's plant, rewritten for the next ([`Task::plant_in`]).
    plant: Option<Box<dyn Plant>>,
}

impl std::fmt::Debug for RolloutBuffers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RolloutBuffers")
            .field("rewards", &self.rewards.len())
            .field("exploration_noise", &self.exploration_noise.len())
            .finish_non_exhaustive()
    }
}

/// A rollout's result besides the buffers it filled.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutSummary {
    /// How it ended.
    pub outcome: Outcome,
    /// How the task makes returns positive.
    pub transform: RewardTransform,
    /// Every tick, when asked for.
    pub trace: Option<Trace>,
    /// Whether it explored, so that [`RolloutBuffers::exploration_noise`]
    /// holds its deviates.
    pub explored: bool,
    /// The return, `Σ r_t`: the rewards added as the rollout ran, in tick
    /// order from `−0.0`, so the bits of `rewards.iter().sum()` without
    /// another pass over them.
    pub total: f64,
}

impl RolloutSummary {
    fn into_result(self, buffers: RolloutBuffers) -> RolloutResult {
        RolloutResult {
            rewards: buffers.rewards,
            outcome: self.outcome,
            transform: self.transform,
            trace: self.trace,
            exploration_noise: self.explored.then_some(buffers.exploration_noise),
        }
    }
}

/// A rollout set up to run: its policy at the start of its movement, its
/// plant placed, its vision model, its phase table and the vectors it
/// fills taken out of its buffers (a vector behind a reference reloads its
/// length at every push), handed back by [`Prepared::finish`].
struct Prepared<'a> {
    plant: &'a mut dyn Plant,
    core: Core<'a>,
}

/// Everything of a [`Prepared`] rollout but its plant.
struct Core<'a> {
    policy: &'a mut HostPolicy,
    table: Option<&'a HostPhaseTable>,
    vision: Vision,
    dofs: usize,
    ext: usize,
    ticks: usize,
    explored: bool,
    transform: RewardTransform,
    rewards: Vec<f64>,
    /// `rewards` summed as they come ([`RolloutSummary::total`]).
    total: f64,
    noise: Vec<f32>,
    history: Vec<ExternalState>,
    commands: &'a mut Vec<firmware_core::DesiredState>,
    slots: (
        &'a mut Vec<f64>,
        &'a mut Vec<f32>,
        &'a mut Vec<ExternalState>,
    ),
}

/// Checks `policy` against `task`, sets its exploration, resets it and
/// places a fresh plant from `options`' seed in `buffers`.
fn prepare<'a>(
    task: &dyn Task,
    policy: &'a mut HostPolicy,
    table: Option<&'a HostPhaseTable>,
    options: &RolloutOptions,
    buffers: &'a mut RolloutBuffers,
) -> Result<Prepared<'a>, RolloutError> {
    let layout = task.layout();
    let shape = policy.shape();
    let dofs = usize::from(shape.dofs);
    if dofs != layout.dofs {
        return Err(RolloutError::DofMismatch {
            task: layout.id,
            policy: dofs,
            expected: layout.dofs,
        });
    }
    let ext = usize::from(shape.ext_dims);
    if ext > layout.ext_dims {
        return Err(RolloutError::ExternalMismatch {
            task: layout.id,
            policy: ext,
            available: layout.ext_dims,
        });
    }
    if !policy.set_exploration(options.exploration) {
        let sigma = options.exploration.map_or(f32::NAN, |e| e.sigma);
        return Err(RolloutError::InvalidExploration(sigma));
    }
    policy.reset();

    let RolloutBuffers {
        rewards: rewards_slot,
        exploration_noise: noise_slot,
        external: history_slot,
        commands,
        plant,
    } = buffers;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let plant = task.plant_in(&mut rng, options.perturbation_scale, plant);
    let mut start = [firmware_core::DesiredState::default(); 8];
    for (s, p) in start.iter_mut().zip(&policy.params().dofs).take(dofs) {
        s.position = p.start;
    }
    plant.begin(start.get(..dofs).unwrap_or(&[]));
    let ticks = layout.ticks();
    let mut rewards = std::mem::take(rewards_slot);
    let noise = std::mem::take(noise_slot);
    let mut history = std::mem::take(history_slot);
    rewards.clear();
    rewards.reserve(ticks);
    history.clear();
    if ext > 0 {
        history.reserve(ticks);
    }
    Ok(Prepared {
        plant,
        core: Core {
            policy,
            table,
            vision: Vision::new(options.vision, options.seed),
            dofs,
            ext,
            ticks,
            explored: options.exploration.is_some(),
            transform: layout.reward_transform,
            rewards,
            total: -0.0,
            noise,
            history,
            commands,
            slots: (rewards_slot, noise_slot, history_slot),
        },
    })
}

impl Core<'_> {
    /// A step's reward, kept and added to the return.
    #[inline(always)]
    fn reward(&mut self, reward: f64) {
        self.rewards.push(reward);
        self.total += reward;
    }

    /// Whether the policy's commands do not depend on the plant.
    fn open_loop(&self) -> bool {
        self.ext == 0
    }

    /// The whole movement's commands (and deviates) of an open-loop
    /// policy, into the buffers.
    fn tick_open_loop(&mut self) {
        let (dofs, ticks) = (self.dofs, self.ticks);
        // Every row is written over; the last rollout's length is kept
        // rather than zeroed again.
        self.commands
            .resize(ticks * dofs, firmware_core::DesiredState::default());
        let noise = if self.explored { ticks * dofs } else { 0 };
        self.noise.resize(noise, 0.0);
        self.policy
            .ticks_open_loop_into(self.table, self.commands, &mut self.noise);
    }

    /// The closed loop's start: no deviates yet.
    fn start_closed_loop(&mut self) {
        self.noise.clear();
        if self.explored {
            self.noise.reserve(self.ticks * self.dofs);
        }
    }

    /// The core's tick `tick` of the closed loop into `out`, the vision's
    /// observation of `external` (the plant's external state now) first.
    #[inline(always)]
    fn tick(
        &mut self,
        tick: usize,
        external: Option<ExternalState>,
        out: &mut TickOutput<HOST_DOFS>,
    ) {
        let observation = if self.ext > 0 {
            self.history.push(external.unwrap_or_default());
            self.vision.observe(tick, &self.history, self.ext)
        } else {
            None
        };
        self.policy.tick_into(observation, self.table, out);
        if let Some(drawn) = self.policy.last_deviates() {
            // A push per dof: `extend_from_slice` calls `memcpy` for the
            // tick's one to eight values.
            for &d in drawn {
                self.noise.push(d);
            }
        }
    }
}

impl Prepared<'_> {
    /// The vectors back into the buffers; the summary.
    fn finish(self, trace: Option<Trace>) -> RolloutSummary {
        let c = self.core;
        let (rewards, noise, history) = c.slots;
        *rewards = c.rewards;
        *noise = c.noise;
        *history = c.history;
        RolloutSummary {
            outcome: self.plant.outcome(),
            transform: c.transform,
            trace,
            explored: c.explored,
            total: c.total,
        }
    }
}

// Never inlined into its two callers, so a profiler can count a rollout's
// loop by this one name (`--toggle-collect='sim_harness::rollout::run'`).
#[inline(never)]
fn run(
    task: &dyn Task,
    policy: &mut HostPolicy,
    cache: Option<&mut PhaseCache>,
    options: &RolloutOptions,
    buffers: &mut RolloutBuffers,
) -> Result<RolloutSummary, RolloutError> {
    let ticks = task.layout().ticks();
    let table = cache.and_then(|c| c.table_for(policy, ticks));
    let prepared = prepare(task, policy, table, options, buffers)?;
    if !options.record {
        return Ok(prepared.run_alone());
    }
    let Prepared { plant, mut core } = prepared;
    let layout = task.layout();
    let recorded_dims = layout.ext_dims.min(3);
    // A recorded rollout ticks step by step with the plant, whatever its
    // policy, so that every row shows the plant's state at its tick.
    let mut trace = {
        let mut columns = vec!["t".to_string()];
        for name in &task.info().dofs {
            columns.extend([
                format!("{name}.cmd"),
                format!("{name}.cmd_vel"),
                format!("{name}.cmd_acc"),
            ]);
        }
        columns.extend(plant.state_columns());
        // The true external state the vision model samples (ball relative
        // to cup): what the expected-state primitive `ȳ` is fitted to.
        for e in 0..recorded_dims {
            columns.push(format!("ext{e}"));
        }
        for e in 0..recorded_dims {
            columns.push(format!("ext{e}.vel"));
        }
        columns.push("reward".into());
        Trace {
            columns,
            rows: Vec::with_capacity(ticks),
        }
    };
    let mut state = Vec::new();
    core.start_closed_loop();
    let mut out = TickOutput::default();
    for tick in 0..ticks {
        let external = if core.ext > 0 { plant.external() } else { None };
        core.tick(tick, external, &mut out);
        let commands = out.desired.get(..core.dofs).unwrap_or(&[]);
        state.clear();
        plant.state(&mut state);
        let mut row = vec![tick as f64 * DT];
        for d in commands {
            row.extend([
                f64::from(d.position),
                f64::from(d.velocity),
                f64::from(d.acceleration),
            ]);
        }
        row.extend(&state);
        let truth = plant.external().unwrap_or_default();
        row.extend(truth.position.iter().take(recorded_dims));
        row.extend(truth.velocity.iter().take(recorded_dims));
        let reward = plant.step(commands, DT, tick);
        row.push(reward);
        trace.rows.push(row);
        core.reward(reward);
    }
    Ok(Prepared { plant, core }.finish(Some(trace)))
}

/// [`rollout_cached_into`] of two rollouts on `task`, `policies[l]` with
/// `options[l]` into `buffers[l]`: the same two results, bit for bit, as
/// one call each. Where the task's plant can run two rollouts at once
/// ([`Plant::with_pair`]: the realistic ball-in-cup arm, in the lanes of a
/// vector) and both policies replay the same phase table, the two run tick
/// by tick together; otherwise one after the other.
pub fn rollout_pair_cached_into(
    task: &dyn Task,
    policies: [&mut HostPolicy; 2],
    cache: &mut PhaseCache,
    options: [&RolloutOptions; 2],
    buffers: [&mut RolloutBuffers; 2],
) -> [Result<RolloutSummary, RolloutError>; 2] {
    let [pa, pb] = policies;
    let [ba, bb] = buffers;
    let alone = |pa: &mut HostPolicy, pb: &mut HostPolicy, cache: &mut PhaseCache, ba, bb| {
        [
            run(task, pa, Some(&mut *cache), options[0], ba),
            run(task, pb, Some(cache), options[1], bb),
        ]
    };
    let ticks = task.layout().ticks();
    if options.iter().any(|o| o.record) {
        return alone(pa, pb, cache, ba, bb);
    }
    let Some(table) = cache.table_for(pa, ticks) else {
        return alone(pa, pb, cache, ba, bb);
    };
    if !pb.fits_phase_table(table) {
        return alone(pa, pb, cache, ba, bb);
    }
    let (ra, rb) = (
        prepare(task, pa, Some(table), options[0], ba),
        prepare(task, pb, Some(table), options[1], bb),
    );
    let (mut ra, mut rb) = match (ra, rb) {
        (Ok(a), Ok(b)) => (a, b),
        (a, b) => {
            // A rollout its task refuses fails before it starts, alone; the
            // other runs alone too.
            return [a, b].map(|r| r.map(|p| p.run_alone()));
        }
    };
    let paired = run_together(&mut ra, &mut rb);
    if !paired {
        return [Ok(ra.run_alone()), Ok(rb.run_alone())];
    }
    [Ok(ra.finish(None)), Ok(rb.finish(None))]
}

impl Prepared<'_> {
    /// The rest of [`run`] for a rollout without a trace (inlined into its
    /// two callers, so that a profiler counts a rollout's loop by
    /// `sim_harness::rollout::run`).
    #[inline(always)]
    fn run_alone(self) -> RolloutSummary {
        let Prepared { plant, mut core } = self;
        if core.open_loop() {
            core.tick_open_loop();
            core.total = plant.step_all(core.commands, core.dofs, DT, &mut core.rewards);
        } else {
            core.start_closed_loop();
            let mut out = TickOutput::default();
            for tick in 0..core.ticks {
                let external = if core.ext > 0 { plant.external() } else { None };
                core.tick(tick, external, &mut out);
                let commands = out.desired.get(..core.dofs).unwrap_or(&[]);
                let reward = plant.step(commands, DT, tick);
                core.reward(reward);
            }
        }
        Prepared { plant, core }.finish(None)
    }
}

/// Two prepared rollouts of one task, their plants stepped together
/// ([`Plant::with_pair`]); `false`, with neither run, if the plants cannot
/// be paired.
// Never inlined, so a profiler counts the paired loop by this name.
#[inline(never)]
fn run_together(a: &mut Prepared<'_>, b: &mut Prepared<'_>) -> bool {
    let (ca, cb) = (&mut a.core, &mut b.core);
    let ticks = ca.ticks.min(cb.ticks);
    let open = ca.open_loop() && cb.open_loop();
    let mut outs = [TickOutput::default(), TickOutput::default()];
    let mut steps = |pair: &mut dyn crate::task::PlantPair| {
        // Nothing is ticked before the plants are paired: unpaired, each
        // rollout runs alone from its start.
        if open {
            ca.tick_open_loop();
            cb.tick_open_loop();
        } else {
            ca.start_closed_loop();
            cb.start_closed_loop();
        }
        let (da, db) = (ca.dofs.max(1), cb.dofs.max(1));
        for tick in 0..ticks {
            let rewards = if open {
                let (ra, rb) = (
                    ca.commands.get(tick * da..(tick + 1) * da).unwrap_or(&[]),
                    cb.commands.get(tick * db..(tick + 1) * db).unwrap_or(&[]),
                );
                pair.step([ra, rb], DT, tick)
            } else {
                let [oa, ob] = &mut outs;
                let external = |l: usize, ext: usize| (ext > 0).then(|| pair.external(l)).flatten();
                let (ea, eb) = (external(0, ca.ext), external(1, cb.ext));
                ca.tick(tick, ea, oa);
                cb.tick(tick, eb, ob);
                let commands = [
                    oa.desired.get(..ca.dofs).unwrap_or(&[]),
                    ob.desired.get(..cb.dofs).unwrap_or(&[]),
                ];
                pair.step(commands, DT, tick)
            };
            ca.reward(rewards[0]);
            cb.reward(rewards[1]);
        }
    };
    a.plant.with_pair(&mut *b.plant, &mut steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history(ticks: usize) -> Vec<ExternalState> {
        (0..ticks)
            .map(|i| ExternalState {
                position: [i as f64, 0.0, 0.0],
                velocity: [0.0; 3],
            })
            .collect()
    }

    #[test]
    fn the_floors_without_floor_are_the_floors() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.0 - f64::EPSILON,
            -1.0 + f64::EPSILON / 2.0,
            2f64.powi(52) + 0.5,
            2f64.powi(53),
            -(2f64.powi(53)),
            2f64.powi(63),
            -(2f64.powi(63)),
            2f64.powi(63) - 1024.0,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..100_000 {
            let bits = rand::RngCore::next_u64(&mut rng);
            values.push(f64::from_bits(bits));
            values.push((bits >> 11) as f64 / 2f64.powi(40) - 4096.0);
        }
        for x in values {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x:e}");
            assert_eq!(x as usize, x.floor() as usize, "{x:e}");
        }
    }

    #[test]
    fn vision_samples_at_200_hz_and_holds_between_samples() {
        let h = history(20);
        let mut v = Vision::new(VisionModel::default(), 0);
        let seen: Vec<f32> = (0..12)
            .map(|i| v.observe(i, &h[..=i], 3).unwrap().position[0])
            .collect();
        // Samples every 5 ms (2.5 ticks), each showing the state of the tick at
        // or before its time and visible from the first tick at or after it.
        assert_eq!(
            seen,
            [0.0, 0.0, 0.0, 2.0, 2.0, 5.0, 5.0, 5.0, 7.0, 7.0, 10.0, 10.0]
        );
    }

    #[test]
    fn vision_latency_delays_what_the_core_sees() {
        let h = history(20);
        let model = VisionModel {
            latency: 0.005,
            ..VisionModel::default()
        };
        let mut v = Vision::new(model, 0);
        assert!(
            v.observe(0, &h[..1], 3).is_none(),
            "nothing has arrived yet"
        );
        assert!(v.observe(1, &h[..2], 3).is_none());
        // The sample taken at t = 0 arrives at 5 ms (tick 2.5 → tick 3).
        assert_eq!(v.observe(3, &h[..4], 3).unwrap().position[0], 0.0);
        assert_eq!(v.observe(6, &h[..7], 3).unwrap().position[0], 2.0);
    }

    #[test]
    fn vision_noise_is_drawn_once_per_sample_and_seeded() {
        let h = history(20);
        let model = VisionModel {
            position_noise: 0.01,
            ..VisionModel::default()
        };
        let (mut a, mut b) = (Vision::new(model, 3), Vision::new(model, 3));
        let first = *a.observe(0, &h[..1], 3).unwrap();
        assert_eq!(
            *a.observe(1, &h[..2], 3).unwrap(),
            first,
            "held between samples"
        );
        assert_ne!(first.position[0], 0.0);
        assert_eq!(
            *b.observe(0, &h[..1], 3).unwrap(),
            first,
            "same seed, same noise"
        );
    }
}
