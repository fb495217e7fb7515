"""Ball-in-a-cup in MuJoCo, a physics engine we did not write, driven by the core.

The thesis's §4.4–4.5 pipeline (imitation, PoWER on the shape, PoWER on the
perceptual coupling, held-out perturbations at 1x and 2x sigma) on our own
MJCF model instead of the project's simulator (sim-harness), to see which of
our results depend on that simulator:

- the cup sits on a 3-axis Cartesian stage (three slide joints carrying
  carriages of different mass), driven by force-limited motors; it stands in
  for the thesis's operational-space-controlled SARCOS arm (§4.5);
- the 0.4 m string is a spatial tendon from the cup's bottom center to the
  ball with a length limit (`limited`, `range="0 0.4"`): slack below 0.4 m, a
  one-sided constraint at it;
- the cup is a hollow cylinder of box geoms the ball can bounce off and fall
  into; physics runs at 1 kHz (two MuJoCo steps per 2 ms control tick);
- every 2 ms the core (`motor_primitives`, the project's firmware-core, never a
  DMP of our own) gives the desired cup position, velocity and acceleration;
  a PD-plus-feedforward law turns them into motor forces, saturated at the
  motors' limits;
- the core sees the ball relative to the cup as a 200 Hz vision system with
  latency would: sampled every 5 ms, available 10 ms later, held in between.

`python mujoco_ball_in_cup.py` runs the whole study and writes its table to
target/mujoco/results.md; `--quick` runs a few rollouts of every stage to check
the machinery (the test in python/tests/test_mujoco_example.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import sys
import time

import motor_primitives as mp
import mujoco
import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[2]
DEMO_CSV = REPO / "sim-harness" / "demos" / "ball-in-cup.csv"

# --- The toy and the task: the project's own constants, so that the two
# simulators differ in their physics only.
# sim-harness/src/tasks/ball_in_cup/physics.rs, `TOY`:
STRING_LENGTH = 0.4  # m, §4.4 ("40cm for our toy")
CUP_RADIUS = 0.035  # m, inner radius (our choice there: a common wooden toy)
CUP_DEPTH = 0.08  # m, inner bottom to rim
BALL_RADIUS = 0.015  # m
# sim-harness/src/tasks/ball_in_cup/task.rs (§4.5):
POSITION_SIGMA = 0.01  # m, initial ball x and y
VELOCITY_SIGMA = 0.1  # m/s, initial ball x' and y'
ALPHA_SHAPE = 100.0  # eq. 4.18, §4.4 (`ALPHA_JOINT`, the Cartesian shape stage)
ALPHA_COUPLING = 10_000.0  # eq. 4.18, §4.5 (`ALPHA_COUPLING`)
# The control tick of the core and of the thesis's controllers (500 Hz, §4.1.1).
DT = 0.002

# --- What only this model has (our choices, none from the thesis).
PHYSICS_DT = 0.001  # s: 1 kHz, so that the 200 Hz vision samples fall on steps
SUBSTEPS = round(DT / PHYSICS_DT)
CUP_WALL = 0.004  # m, wall and bottom thickness
CUP_SEGMENTS = 24  # boxes around the wall; the ball (r = 15 mm) never fits a gap
BALL_MASS = 0.01  # kg: a 3 cm ball of beech wood (~700 kg/m^3)
# The stage: the x carriage carries the y carriage, which carries the z
# carriage with the cup. Masses in kg, as a small belt-driven gantry might have.
CARRIAGE_MASS = {"x": 1.5, "y": 0.8, "z": 0.35}
CUP_MASS = 0.05
# Motor force limits, N. Played back, the bundled swing needs at most about
# 30 N on x and 31 N on z (its 0.6 m yank in 0.25 s accelerates the cup by
# 55 m/s^2); the limits leave headroom for learned and coupled motions, as a
# stage sized for the task would, and clip anything wilder.
FORCE_LIMIT = {"x": 60.0, "y": 40.0, "z": 40.0}
STAGE_DAMPING = 2.0  # N s/m, viscous friction of each axis, unknown to the controller
# Where the stage holds the cup at the start (world frame, m); the model has no
# floor, so this only places the traces.
CUP_HOME = (0.0, 0.0, 1.0)
# PD gains of the tracking controller: 10 Hz bandwidth, critically damped, a
# tenth of the 500 Hz control rate.
TRACKING_OMEGA = 2.0 * math.pi * 10.0
KP = TRACKING_OMEGA**2
KD = 2.0 * TRACKING_OMEGA
# Vision: the thesis's two-camera blob tracker (§4.1.1) at the project's
# 200 Hz (sim-harness/src/rollout.rs, `VisionModel`); the latency is ours
# (the thesis gives none), two frames' worth for exposure, blob detection and
# triangulation.
VISION_RATE = 200.0
VISION_LATENCY = 0.010
# Contact: MuJoCo's soft contacts with a low damping ratio, so the ball
# bounces off the wall like wood on wood (restitution about 0.5, as the
# project's reflection factor 1.5 of eq. 4.12 gives).
CONTACT_SOLREF = "0.004 0.22"
# The string's length limit, as stiff as 1 kHz steps allow (time constant two
# steps) and critically damped, so the taut string neither rings nor stretches
# by more than a fraction of a millimetre under the yank.
STRING_SOLREF = "0.002 1"

AXES = ("x", "y", "z")


def mjcf() -> str:
    """The MJCF model: the stage with the cup, the ball and the string."""
    r_mid = CUP_RADIUS + CUP_WALL / 2.0
    # Half the arc of one segment, with 10 % overlap so no seam opens.
    half_width = 1.1 * math.pi * r_mid / CUP_SEGMENTS
    half_height = CUP_DEPTH / 2.0
    walls = []
    for i in range(CUP_SEGMENTS):
        a = 2.0 * math.pi * i / CUP_SEGMENTS
        walls.append(
            f'<geom name="wall{i}" type="box" size="{CUP_WALL / 2} {half_width:.6f} {half_height}" '
            f'pos="{r_mid * math.cos(a):.6f} {r_mid * math.sin(a):.6f} {half_height}" '
            f'euler="0 0 {math.degrees(a):.6f}" class="cup"/>'
        )
    walls = "\n            ".join(walls)
    hx, hy, hz = CUP_HOME
    cup_inertia = CUP_MASS * CUP_RADIUS**2
    carriage = {a: f'mass="{CARRIAGE_MASS[a]}" diaginertia="0.01 0.01 0.01"' for a in AXES}
    motors = "\n        ".join(
        f'<motor name="motor_{a}" joint="stage_{a}" gear="1" ctrllimited="true" '
        f'ctrlrange="{-FORCE_LIMIT[a]} {FORCE_LIMIT[a]}" forcelimited="true" '
        f'forcerange="{-FORCE_LIMIT[a]} {FORCE_LIMIT[a]}"/>'
        for a in AXES
    )
    return f"""
<mujoco model="ball-in-a-cup on a Cartesian stage">
  <option timestep="{PHYSICS_DT}" gravity="0 0 -9.81" integrator="Euler"/>
  <default>
    <default class="cup">
      <geom rgba="0.8 0.55 0.3 1" condim="3" friction="0.4 0.005 0.0001" solref="{CONTACT_SOLREF}"/>
    </default>
  </default>
  <worldbody>
    <body name="carriage_x" pos="{hx} {hy} {hz}">
      <joint name="stage_x" type="slide" axis="1 0 0" damping="{STAGE_DAMPING}"/>
      <inertial pos="0 0 0" {carriage["x"]}/>
      <body name="carriage_y">
        <joint name="stage_y" type="slide" axis="0 1 0" damping="{STAGE_DAMPING}"/>
        <inertial pos="0 0 0" {carriage["y"]}/>
        <body name="carriage_z">
          <joint name="stage_z" type="slide" axis="0 0 1" damping="{STAGE_DAMPING}"/>
          <inertial pos="0 0 0" {carriage["z"]}/>
          <body name="cup">
            <inertial pos="0 0 {CUP_DEPTH / 2}" mass="{CUP_MASS}" diaginertia="{cup_inertia} {cup_inertia} {cup_inertia}"/>
            <geom name="bottom" type="cylinder" size="{CUP_RADIUS + CUP_WALL} {CUP_WALL / 2}" pos="0 0 {-CUP_WALL / 2}" class="cup"/>
            {walls}
            <site name="anchor" pos="0 0 0" size="0.003"/>
          </body>
        </body>
      </body>
    </body>
    <body name="ball" pos="{hx} {hy} {hz - STRING_LENGTH}">
      <freejoint name="ball"/>
      <geom name="ball" type="sphere" size="{BALL_RADIUS}" mass="{BALL_MASS}" rgba="0.7 0.2 0.1 1"
            condim="3" friction="0.4 0.005 0.0001" solref="{CONTACT_SOLREF}"/>
      <site name="ball" pos="0 0 0" size="0.003"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="string" limited="true" range="0 {STRING_LENGTH}" width="0.001" solreflimit="{STRING_SOLREF}">
      <site site="anchor"/>
      <site site="ball"/>
    </spatial>
  </tendon>
  <actuator>
        {motors}
  </actuator>
</mujoco>
"""


@dataclasses.dataclass
class Rollout:
    """What one rollout produced."""

    rewards: np.ndarray  # per control tick; eq. 4.18 at the rim crossing, 0 elsewhere
    success: bool  # the ball's center is inside the cup at the end
    miss: float | None  # offset from the cup's axis where it came down through the rim plane, m
    tracking_error: float  # largest |cup - desired| over the rollout, m
    saturated: float  # fraction of ticks with a motor at its force limit
    max_stretch: float  # largest string length beyond 0.4 m, m
    trace: dict[str, np.ndarray] | None  # every tick, when recorded

    @property
    def ret(self) -> float:
        return float(self.rewards.sum())


class Vision:
    """The ball relative to the cup as the core sees it: sampled at
    `rate` Hz, each sample usable `latency` s after it was taken, held until
    the next one is usable; nothing before the first one is."""

    def __init__(self, rate: float = VISION_RATE, latency: float = VISION_LATENCY):
        # The sample period and latency in physics steps: both fall on steps.
        self.period = round(1.0 / (rate * PHYSICS_DT))
        self.delay = round(latency / PHYSICS_DT)
        if abs(self.period * PHYSICS_DT * rate - 1.0) > 1e-9 or abs(self.delay * PHYSICS_DT - latency) > 1e-12:
            raise ValueError("the vision's period and latency must be whole physics steps")
        self.samples: list[tuple[int, np.ndarray, np.ndarray]] = []

    def reset(self) -> None:
        self.samples = []

    def record(self, step: int, position: np.ndarray, velocity: np.ndarray) -> None:
        """Offers the true state at physics step `step`; kept if it is a sample time."""
        if step % self.period == 0:
            self.samples.append((step, position.copy(), velocity.copy()))

    def observe(self, step: int):
        """The newest sample usable at physics step `step`, or None."""
        usable = None
        for taken, p, v in reversed(self.samples):
            if taken + self.delay <= step:
                usable = (p, v)
                break
        return usable


class World:
    """The MuJoCo model with its controller and vision: one `tick` per 2 ms."""

    def __init__(self, vision: Vision | None = None):
        self.model = mujoco.MjModel.from_xml_string(mjcf())
        self.data = mujoco.MjData(self.model)
        self.vision = vision or Vision()
        m = self.model
        self.stage = np.array([m.joint(f"stage_{a}").dofadr[0] for a in AXES])
        if list(self.stage) != [0, 1, 2]:
            raise RuntimeError("the stage's joints must be the model's first dofs")
        ball = m.joint("ball")
        self.ball_q = int(ball.qposadr[0])
        self.ball_v = int(ball.dofadr[0])
        self.string = m.tendon("string").id
        self.limit = np.array([FORCE_LIMIT[a] for a in AXES])
        self.home = np.array(CUP_HOME)
        # The controller's model of the stage: its (constant, diagonal) mass
        # matrix and gravity load, from MuJoCo at rest. It knows neither the
        # stage's friction nor the string's pull.
        mujoco.mj_resetData(m, self.data)
        mujoco.mj_forward(m, self.data)
        full = np.zeros((m.nv, m.nv))
        try:
            mujoco.mj_fullM(m, self.data, full)  # MuJoCo 4
        except TypeError:
            mujoco.mj_fullM(m, full, self.data.qM)  # MuJoCo 3
        self.mass = np.diag(full)[self.stage].copy()
        self.gravity_load = self.data.qfrc_bias[self.stage].copy()
        self.mass_list = [float(v) for v in self.mass]
        self.gravity_list = [float(v) for v in self.gravity_load]
        self.limit_list = [float(v) for v in self.limit]
        # The rim plane's height above the stage's zero, for the crossing test
        # on the ball's world height minus the stage's z.
        self.rim_offset = CUP_HOME[2] + CUP_DEPTH
        self.step_index = 0

    def reset(self, ball_offset=(0.0, 0.0), ball_velocity=(0.0, 0.0)) -> None:
        """The cup at home, at rest; the ball hanging on the taut string below
        it, moved by `ball_offset` (m, x and y) and moving with
        `ball_velocity` (m/s, x and y), as the project's task starts it."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        dx, dy = ball_offset
        below = math.sqrt(max(STRING_LENGTH**2 - dx * dx - dy * dy, 0.0))
        d.qpos[self.ball_q : self.ball_q + 3] = self.home + np.array([dx, dy, -below])
        d.qpos[self.ball_q + 3 : self.ball_q + 7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[self.ball_v : self.ball_v + 3] = (ball_velocity[0], ball_velocity[1], 0.0)
        mujoco.mj_forward(m, d)
        self.step_index = 0
        self.vision.reset()
        self.vision.record(0, *self.relative())

    def cup(self) -> np.ndarray:
        """The cup frame's origin (inner bottom center, the string's anchor), world."""
        return self.home + self.data.qpos[:3]

    def relative(self) -> tuple[np.ndarray, np.ndarray]:
        """The ball's position and velocity relative to the cup, world axes."""
        d = self.data
        p = d.qpos[self.ball_q : self.ball_q + 3] - self.cup()
        v = d.qvel[self.ball_v : self.ball_v + 3] - d.qvel[:3]
        return p, v

    def observation(self):
        return self.vision.observe(self.step_index)

    def forces(self, position, velocity, acceleration) -> list[float]:
        """PD plus feedforward, the stage's version of an operational-space
        law: F = M (a_d + Kp (x_d - x) + Kd (v_d - v)) + gravity, saturated.
        Plain floats: on 3-vectors they are several times faster than numpy,
        and this runs every tick."""
        qpos, qvel = self.data.qpos, self.data.qvel
        out = []
        for i in range(3):
            f = self.mass_list[i] * (
                acceleration[i] + KP * (position[i] - qpos[i]) + KD * (velocity[i] - qvel[i])
            ) + self.gravity_list[i]
            limit = self.limit_list[i]
            out.append(limit if f > limit else -limit if f < -limit else f)
        return out

    def tick(self, position, velocity, acceleration):
        """One 2 ms control tick: forces from the desired state, held over
        the physics steps. Returns the forces and, if the ball's center came
        down through the rim plane during the tick, its (x, y) offset from the
        cup's axis there."""
        d = self.data
        f = self.forces(position, velocity, acceleration)
        d.ctrl[:] = f
        crossing = None
        bz = self.ball_q + 2
        for _ in range(SUBSTEPS):
            before = d.qpos[bz] - d.qpos[2]
            mujoco.mj_step(self.model, d)
            self.step_index += 1
            if self.step_index % self.vision.period == 0:
                self.vision.record(self.step_index, *self.relative())
            after = d.qpos[bz] - d.qpos[2]
            if crossing is None and before - self.rim_offset > 0.0 >= after - self.rim_offset:
                p, _ = self.relative()
                crossing = (float(p[0]), float(p[1]))
        return f, crossing

    def inside(self) -> bool:
        p, _ = self.relative()
        return bool(math.hypot(p[0], p[1]) < CUP_RADIUS and 0.0 < p[2] < CUP_DEPTH)

    def string_length(self) -> float:
        return float(self.data.ten_length[self.string])


def run(world: World, source, ticks: int, alpha: float, offset=(0.0, 0.0), velocity=(0.0, 0.0), record=False) -> Rollout:
    """One rollout: `source.tick(observation)` gives the desired cup position,
    velocity and acceleration (relative to home) every 2 ms; the reward is
    eq. 4.18 at the first downward rim crossing."""
    world.reset(offset, velocity)
    source.reset()
    rewards = np.zeros(ticks)
    rewarded = False
    miss = None
    worst_error = 0.0
    saturated = 0
    stretch = 0.0
    rows = [] if record else None
    for k in range(ticks):
        observation = world.observation()
        if rows is not None:
            ext_p, ext_v = world.relative()
            cup = world.cup() - world.home
        pos, vel, acc = ([float(x) for x in a] for a in source.tick(observation))
        q = world.data.qpos
        worst_error = max(worst_error, abs(q[0] - pos[0]), abs(q[1] - pos[1]), abs(q[2] - pos[2]))
        force, crossing = world.tick(pos, vel, acc)
        if any(abs(f) >= lim for f, lim in zip(force, world.limit_list)):
            saturated += 1
        stretch = max(stretch, world.string_length() - STRING_LENGTH)
        if crossing is not None and not rewarded:
            rewarded = True
            x, y = crossing
            miss = math.hypot(x, y)
            rewards[k] = math.exp(-alpha * (x * x + y * y))
        if rows is not None:
            rows.append(np.concatenate(([k * DT], pos, vel, acc, cup, ext_p, ext_v, force, [rewards[k]])))
    trace = None
    if rows is not None:
        table = np.array(rows)
        names = ["t"] + [f"cmd_{a}" for a in AXES] + [f"cmd_vel_{a}" for a in AXES] + [f"cmd_acc_{a}" for a in AXES]
        names += [f"cup_{a}" for a in AXES] + [f"ext_{a}" for a in AXES] + [f"ext_vel_{a}" for a in AXES]
        names += [f"force_{a}" for a in AXES] + ["reward"]
        trace = {n: table[:, i] for i, n in enumerate(names)}
    return Rollout(rewards, world.inside(), miss, worst_error, saturated / ticks, stretch, trace)


def load_demo(path: pathlib.Path = DEMO_CSV) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bundled swing: times, cup positions (relative to its start, m)
    and the ball relative to the cup, as the project's CSV format has them."""
    with open(path) as f:
        header = [h.strip() for h in next(line for line in f if line.strip() and not line.startswith("#")).split(",")]
    table = np.loadtxt(path, delimiter=",", comments="#", skiprows=1)
    col = {n: i for i, n in enumerate(header)}
    t = table[:, col["t"]]
    cup = table[:, [col[f"cup_{a}"] for a in AXES]]
    ext = table[:, [col[f"ext_ball_{a}"] for a in AXES]]
    return t, cup, ext


class Playback:
    """The demonstration itself as the desired state (velocity and
    acceleration by central differences), no primitive in between: what the
    swing does in this model when the stage tracks it."""

    def __init__(self, t: np.ndarray, cup: np.ndarray):
        if not np.allclose(np.diff(t), DT):
            raise ValueError("the demonstration must be sampled at the 2 ms control tick")
        self.pos = cup
        self.vel = np.gradient(cup, DT, axis=0)
        self.acc = np.gradient(self.vel, DT, axis=0)
        self.k = 0

    def reset(self) -> None:
        self.k = 0

    def tick(self, observation=None):
        k = min(self.k, len(self.pos) - 1)
        self.k += 1
        return self.pos[k], self.vel[k], self.acc[k]


# --- The pipeline. Everything below drives the core through the
# `motor_primitives` package: imitation, the core's tick and PoWER are the
# project's Rust code, never a copy.

NAMES = ["cup_x", "cup_y", "cup_z"]
EXT_NAMES = ["ext_ball_x", "ext_ball_y", "ext_ball_z"]
SHAPE_KERNELS = 31  # §4.4, and the project's Cartesian task
COUPLING_KERNELS = 13  # §4.5
# PoWER's settings: host-trainer/src/learn/tuning.rs (`BallInCup`, PoWER):
# sigma 100 on the shape weights; `COUPLING_SIGMA` 10 on the gains in units
# of the cup acceleration they cause; one new rollout per update.
SHAPE_SIGMA = 100.0
COUPLING_SIGMA = 10.0
# The hand-tuned coupling's grid: host-trainer/src/pipeline/hand_tuned.rs.
POSITION_GAINS = (0.0, 10.0, 25.0, 50.0, 100.0)  # 1/s^2
VELOCITY_GAINS = (0.0, 2.0, 5.0, 10.0)  # 1/s

# Named seed streams, so that no two stages ever share random numbers and the
# held-out states are never seen while learning or tuning.
STREAMS = {"shape": 1, "hand-tuning": 2, "coupling": 3, "coupling-test": 4, "held-out": 5, "coupling-learner": 6}


def stream(seed: int, name: str) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(STREAMS[name],))))


def stream_seed(seed: int, name: str) -> int:
    """A 63-bit seed for a learner, from the named stream."""
    return int(stream(seed, name).integers(0, 2**63 - 1))


@dataclasses.dataclass
class Config:
    """How much of every stage one run does."""

    shape_rollouts: int = 150  # the project's `PipelineConfig::cartesian`
    coupling_rollouts: int = 1000  # counting every perturbation (project: 1000)
    perturbation_batch: int = 5  # perturbations each candidate is averaged over (project: 5)
    tuning_trials: int = 20  # states each hand-tuning pair is tried on (project: 20)
    # Fewer than the project's 20 test states, 200 held-out states and a
    # curve point after every update: a MuJoCo rollout costs ~30 ms of CPU
    # against the Rust simulator's ~0.3 ms, and the full run must stay under
    # 10 minutes on a 2-core machine.
    test_trials: int = 10  # the coupling curve's fixed test states
    curve_every: int = 50  # rollouts between points of the coupling curve
    held_out: int = 100  # held-out states per scale and coupling
    position_gains: tuple = POSITION_GAINS
    velocity_gains: tuple = VELOCITY_GAINS
    latency: float = VISION_LATENCY

    @staticmethod
    def quick() -> "Config":
        """A few rollouts of every stage: the machinery, not a result."""
        return Config(
            shape_rollouts=4,
            coupling_rollouts=4,
            perturbation_batch=2,
            tuning_trials=2,
            test_trials=2,
            curve_every=2,
            held_out=3,
            position_gains=(0.0, 25.0),
            velocity_gains=(5.0,),
        )


def draw_states(rng: np.random.Generator, n: int, scale: float) -> list[tuple[tuple, tuple]]:
    """`n` initial ball states at `scale` x sigma: offsets (x, y) and
    velocities (x', y'), as the project's task draws them."""
    z = rng.standard_normal((n, 4))
    return [
        ((POSITION_SIGMA * scale * a, POSITION_SIGMA * scale * b), (VELOCITY_SIGMA * scale * c, VELOCITY_SIGMA * scale * d))
        for a, b, c, d in z
    ]


class CoreSource:
    """The core running `policy`: its tick is the desired cup state."""

    def __init__(self, policy):
        self.core = policy.core()
        # An uncoupled policy takes no observation.
        self.coupled = policy.coupling_kernels > 0

    def reset(self) -> None:
        self.core.reset()

    def tick(self, observation=None):
        return self.core.tick(observation if self.coupled else None)


class Sim:
    """Rollouts of policies in one World, counting them."""

    def __init__(self, latency: float, ticks: int):
        self.world = World(Vision(latency=latency))
        self.ticks = ticks
        self.rollouts = 0
        self.worst_tracking = 0.0
        self.saturated_ticks = 0.0

    def run(self, policy, alpha: float, state=((0.0, 0.0), (0.0, 0.0)), record=False) -> Rollout:
        source = CoreSource(policy)
        result = run(self.world, source, self.ticks, alpha, state[0], state[1], record)
        self.rollouts += 1
        self.worst_tracking = max(self.worst_tracking, result.tracking_error)
        self.saturated_ticks += result.saturated * self.ticks
        return result

    def score(self, policy, alpha: float, states) -> dict:
        results = [self.run(policy, alpha, s) for s in states]
        return {
            "return": float(np.mean([r.ret for r in results])),
            "success": float(np.mean([r.success for r in results])),
            "successes": int(sum(r.success for r in results)),
            "trials": len(results),
        }


# What PoWER learns in the coupling stage, in the CLI's words (`host-trainer
# learn --params`): kappa and delta, only from each ball axis to the cup axis
# of the same name, explored in units of the cup acceleration they cause.
COUPLING_PARAMS = "coupling,diagonal,physical"


def learner(policy, params: str, sigma: float, seed: int, remember_initial: bool = False):
    """PoWER with the project's settings for the Cartesian ball-in-a-cup
    (`task=` picks host-trainer's tuning table: one new rollout per update),
    exploring with `sigma`, as the pipeline ran before it learned the
    coupling from zero gains: the 10 best rollouts ever seen reused, σ fixed,
    the start remembered only when asked (the README's MuJoCo figures)."""
    return mp.Learner(
        "power",
        policy,
        params=params,
        sigma=sigma,
        seed=seed,
        task=mp.Task("ball-in-cup"),
        memory=10,
        window=0,
        adapt_variance=False,
        remember_initial=remember_initial,
    )


def ask_batch(learner) -> list:
    """Every candidate of the learner's next batch (PoWER's is one)."""
    return [learner.ask() for _ in range(learner.batch)]


def shape_stage(sim: Sim, t, cup, cfg: Config, seed: int, log) -> dict:
    """§4.4: imitate the bundled swing, then PoWER on the shape weights from
    the nominal initial state; after every update the mean policy runs once
    (the learning curve, as the project's `learn` scores it)."""
    imitated = mp.imitate(t, cup, names=NAMES, kernels=SHAPE_KERNELS)
    imitation = sim.run(imitated, ALPHA_SHAPE)
    power = learner(imitated, "weights", SHAPE_SIGMA, stream_seed(seed, "shape"))
    curve = []  # (rollouts so far, return, success) of the mean policy
    tried = []  # success of every exploratory rollout
    tells = 0
    done = 0
    while done < cfg.shape_rollouts:
        candidates = ask_batch(power)
        results = [sim.run(c, ALPHA_SHAPE) for c in candidates]
        for c, r in zip(candidates, results):
            power.tell(c, r.rewards)
        tells += len(candidates)
        done += len(candidates)
        tried += [r.success for r in results]
        mean = sim.run(power.mean, ALPHA_SHAPE)
        curve.append((done, mean.ret, mean.success))
        log(f"shape {done}/{cfg.shape_rollouts}: return {mean.ret:.3f} {'in' if mean.success else 'out'}")
    first = next((n for n, _, s in curve if s), None)
    last_failure = max((i for i, (_, _, s) in enumerate(curve) if not s), default=None)
    constant = curve[0][0] if last_failure is None else (curve[last_failure + 1][0] if last_failure + 1 < len(curve) else None)
    return {
        "imitated": imitated,
        "imitation": {"return": imitation.ret, "success": imitation.success, "miss": imitation.miss},
        "learned": power.mean,
        "curve": curve,
        "first_success": first,
        "constant_success": constant,
        "failed_after_100": [sum(1 for s in tried[100:] if not s), max(len(tried) - 100, 0)],
        "tells": tells,
    }


def with_expected_state(sim: Sim, learned, t) -> tuple:
    """§4.5: `ybar` from the learned motion. The learned, uncoupled policy
    runs once from the nominal state; the ball's position relative to the cup
    along that rollout (the true state, not the vision's) is fitted as the
    expected-state primitive by the package's imitation, and the shape of the
    learned policy is put back untouched, with zero gains."""
    nominal = sim.run(learned, ALPHA_COUPLING, record=True)
    tr = nominal.trace
    commanded = np.column_stack([tr[f"cmd_{a}"] for a in AXES])
    ext = np.column_stack([tr[f"ext_{a}"] for a in AXES])
    ext_vel = np.column_stack([tr[f"ext_vel_{a}"] for a in AXES])
    fitted = mp.imitate(
        tr["t"], commanded, names=NAMES, kernels=SHAPE_KERNELS, ext=ext, coupling_kernels=COUPLING_KERNELS, ext_names=EXT_NAMES
    )
    fitted.starts = learned.starts
    fitted.start_velocities = learned.start_velocities
    fitted.goals = learned.goals
    fitted.amplitudes = learned.amplitudes
    fitted.weights = learned.weights
    # With zero gains the coupled policy must command exactly the learned
    # motion; otherwise the comparison "with and without coupling" would
    # compare two different swings.
    a, b = learned.core(), fitted.core()
    a.reset()
    b.reset()
    for k in range(len(t)):
        ea = a.tick()
        eb = b.tick((ext[k], ext_vel[k]))
        if not all(np.array_equal(x, y) for x, y in zip(ea, eb)):
            raise RuntimeError(f"the zero-gain coupled policy departs from the learned one at tick {k}")
    return fitted, nominal


def hand_tuned_gains(policy, kp: float, kd: float):
    """`policy` with the cup following the ball's horizontal deviation like a
    PD controller, `Kp (y - ybar) + Kd (y' - ybar')` of cup acceleration along
    x and y, over the whole movement: the project's hand-tuned rule
    (host-trainer/src/pipeline/hand_tuned.rs). The coupling term reaches dof
    k's acceleration as `tau^2 s_k` times the gain (eq. 3.3 with 3.13,
    `s_k = g_k - y0_k + a_k`), hence the division."""
    tau = policy.constants["tau"]
    scale = np.asarray(policy.goals) - np.asarray(policy.starts) + np.asarray(policy.amplitudes)
    kappa = np.zeros_like(np.asarray(policy.kappa))
    delta = np.zeros_like(kappa)
    for k in range(2):  # x and y: no vertical coupling
        if scale[k] != 0.0:
            kappa[k, :, k] = kp / (tau * tau * scale[k])
            delta[k, :, k] = kd / (tau * tau * scale[k])
    tuned = mp.Policy.from_json(policy.to_json())
    tuned.kappa = kappa
    tuned.delta = delta
    return tuned


def hand_tune(sim: Sim, coupled, cfg: Config, seed: int, log) -> dict:
    """The person's trial and error: every gain pair of the grid on the same
    few perturbed states (1x sigma, their own stream); the most successes,
    then the best mean return, wins."""
    states = draw_states(stream(seed, "hand-tuning"), cfg.tuning_trials, 1.0)
    best = None
    for kp in cfg.position_gains:
        for kd in cfg.velocity_gains:
            policy = hand_tuned_gains(coupled, kp, kd)
            s = sim.score(policy, ALPHA_COUPLING, states)
            key = (s["success"], s["return"])
            if best is None or key > best["key"]:
                best = {"key": key, "kp": kp, "kd": kd, "policy": policy, "tuning": s}
    log(f"hand-tuned: Kp {best['kp']} 1/s^2, Kd {best['kd']} 1/s ({best['tuning']['successes']}/{cfg.tuning_trials} in)")
    return best


def converged_after(curve) -> int | None:
    """Rollouts after which the test return first comes within 5 % of its
    final level (the mean over the last fifth of the curve) and stays above
    90 % of it: the project's definition (host-trainer/src/pipeline/run.rs)."""
    values = [v for _, v, _ in curve]
    tail = max(-(-len(values) // 5), 1)
    level = float(np.mean(values[-tail:])) if values else 0.0
    if level <= 0.0:
        return None
    for i, (n, v, _) in enumerate(curve):
        if v >= 0.95 * level and all(w >= 0.9 * level for w in values[i:]):
            return n
    return None


def coupling_stage(sim: Sim, start, cfg: Config, seed: int, log) -> dict:
    """§4.5: PoWER on the coupling gains from the hand-tuned start, every
    candidate's per-tick rewards averaged over `perturbation_batch` freshly
    drawn 1x sigma states (no fixed set, as in the thesis); every
    `curve_every` rollouts the mean policy is scored on a fixed test set."""
    # As in the project's pipeline, the hand-tuned start also runs unexplored
    # in PoWER's first batch, so that its first update cannot throw it away.
    power = learner(start, COUPLING_PARAMS, COUPLING_SIGMA, stream_seed(seed, "coupling-learner"), remember_initial=True)
    training = stream(seed, "coupling")
    test = draw_states(stream(seed, "coupling-test"), cfg.test_trials, 1.0)
    s0 = sim.score(start, ALPHA_COUPLING, test)
    curve = [(0, s0["return"], s0["success"])]
    tells = 0
    done = 0
    next_point = cfg.curve_every
    while done < cfg.coupling_rollouts:
        for c in ask_batch(power):
            states = draw_states(training, cfg.perturbation_batch, 1.0)
            power.tell(c, np.mean([sim.run(c, ALPHA_COUPLING, s).rewards for s in states], axis=0))
            done += cfg.perturbation_batch
            tells += 1
        if done >= next_point or done >= cfg.coupling_rollouts:
            s = sim.score(power.mean, ALPHA_COUPLING, test)
            curve.append((done, s["return"], s["success"]))
            next_point += cfg.curve_every
            log(f"coupling {done}/{cfg.coupling_rollouts}: test return {s['return']:.3f}, {100 * s['success']:.0f} % in")
    # The curve starts with the hand-tuned gains themselves (rollout 0).
    beats = next((n for n, v, _ in curve[1:] if v > curve[0][1]), None)
    return {"learned": power.mean, "curve": curve, "tells": tells, "converged_after": converged_after(curve), "beats_hand_tuned_after": beats}


def held_out(sim: Sim, policies: dict, cfg: Config, seed: int) -> dict:
    """Success on states never seen in learning or tuning, at 1x and 2x
    sigma: the same standard-normal draws at both scales, so 2x sigma is the
    1x set pushed twice as far."""
    out = {}
    base = draw_states(stream(seed, "held-out"), cfg.held_out, 1.0)
    for scale in (1.0, 2.0):
        states = [((scale * a, scale * b), (scale * c, scale * d)) for (a, b), (c, d) in base]
        for label, policy in policies.items():
            out[f"{label}@{scale:g}"] = sim.score(policy, ALPHA_COUPLING, states)
    return out


def one_run(seed: int, cfg: Config, out: pathlib.Path, verbose: bool) -> dict:
    """The whole pipeline for one seed; writes the run's policies and curves."""
    started = time.perf_counter()
    run_dir = out / f"run-{seed}"
    run_dir.mkdir(parents=True, exist_ok=True)

    def log(text: str) -> None:
        if verbose:
            print(f"[seed {seed}] {text}", flush=True)

    t, cup, _ = load_demo()
    sim = Sim(cfg.latency, len(t))
    shape = shape_stage(sim, t, cup, cfg, seed, log)
    coupled, nominal = with_expected_state(sim, shape["learned"], t)
    tuned = hand_tune(sim, coupled, cfg, seed, log)
    coupling = coupling_stage(sim, tuned["policy"], cfg, seed, log)
    evaluation = held_out(sim, {"none": shape["learned"], "hand-tuned": tuned["policy"], "learned": coupling["learned"]}, cfg, seed)
    for name, policy in [
        ("imitated", shape["imitated"]),
        ("learned", shape["learned"]),
        ("coupled-zero-gains", coupled),
        ("coupled-hand-tuned", tuned["policy"]),
        ("coupled-learned", coupling["learned"]),
    ]:
        policy.save(str(run_dir / f"{name}.json"))
    write_csv(run_dir / "shape-curve.csv", ["rollouts", "return", "success"], shape["curve"])
    write_csv(run_dir / "coupling-curve.csv", ["rollouts", "test_return", "test_success"], coupling["curve"])
    tr = nominal.trace
    write_csv(run_dir / "learned-rollout.csv", list(tr), zip(*tr.values()))
    result = {
        "seed": seed,
        "imitation": shape["imitation"],
        "first_success": shape["first_success"],
        "constant_success": shape["constant_success"],
        "failed_after_100": shape["failed_after_100"],
        "shape_curve": shape["curve"],
        "shape_tells": shape["tells"],
        "hand_tuned": {"kp": tuned["kp"], "kd": tuned["kd"], "tuning": tuned["tuning"]},
        "coupling_curve": coupling["curve"],
        "coupling_tells": coupling["tells"],
        "converged_after": coupling["converged_after"],
        "beats_hand_tuned_after": coupling["beats_hand_tuned_after"],
        "held_out": evaluation,
        "rollouts": sim.rollouts,
        "worst_tracking_error": sim.worst_tracking,
        "saturated_fraction": sim.saturated_ticks / (sim.rollouts * sim.ticks),
        "learned_nominal": {"tracking_error": nominal.tracking_error, "max_stretch": nominal.max_stretch, "saturated": nominal.saturated},
        "seconds": time.perf_counter() - started,
    }
    # Each run's figures on their own, as soon as it ends.
    (run_dir / "run.json").write_text(to_json(result))
    return json.loads(to_json(result))


def to_json(value) -> str:
    """JSON of results that may hold numpy scalars."""
    return json.dumps(value, indent=1, default=lambda o: o.item() if hasattr(o, "item") else str(o))


def write_csv(path: pathlib.Path, header, rows) -> None:
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for row in rows:
            f.write(",".join(f"{float(v):.9g}" for v in row) + "\n")


def svg_curves(path: pathlib.Path, title: str, xlabel: str, ylabel: str, series: list[tuple[str, list, list]], baseline=None) -> None:
    """A small line plot as SVG (no plotting library needed): one polyline
    per (label, x, y) series, an optional dashed horizontal baseline."""
    w, h, left, right, top, bottom = 640, 360, 60, 20, 30, 45
    xs = [x for _, xx, _ in series for x in xx] or [0.0, 1.0]
    ys = [y for _, _, yy in series for y in yy] + ([baseline[1]] if baseline else [])
    x0, x1 = min(xs), max(xs) if max(xs) > min(xs) else min(xs) + 1.0
    y0, y1 = min(0.0, min(ys, default=0.0)), max(1.0, max(ys, default=1.0))
    sx = lambda x: left + (x - x0) / (x1 - x0) * (w - left - right)  # noqa: E731
    sy = lambda y: h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom)  # noqa: E731
    colors = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
        f'<rect width="{w}" height="{h}" fill="white"/>',
        f'<text x="{w / 2}" y="18" text-anchor="middle" font-size="14">{title}</text>',
        f'<line x1="{left}" y1="{h - bottom}" x2="{w - right}" y2="{h - bottom}" stroke="black"/>',
        f'<line x1="{left}" y1="{top}" x2="{left}" y2="{h - bottom}" stroke="black"/>',
        f'<text x="{w / 2}" y="{h - 8}" text-anchor="middle">{xlabel}</text>',
        f'<text x="14" y="{h / 2}" text-anchor="middle" transform="rotate(-90 14 {h / 2})">{ylabel}</text>',
    ]
    for i in range(5):
        xv, yv = x0 + i * (x1 - x0) / 4, y0 + i * (y1 - y0) / 4
        parts.append(f'<text x="{sx(xv):.1f}" y="{h - bottom + 15}" text-anchor="middle">{xv:g}</text>')
        parts.append(f'<text x="{left - 5}" y="{sy(yv) + 4:.1f}" text-anchor="end">{yv:.2g}</text>')
    if baseline:
        label, value = baseline
        parts.append(f'<line x1="{left}" y1="{sy(value):.1f}" x2="{w - right}" y2="{sy(value):.1f}" stroke="gray" stroke-dasharray="6 4"/>')
        parts.append(f'<text x="{w - right - 4}" y="{sy(value) - 4:.1f}" text-anchor="end" fill="gray">{label}</text>')
    for i, (label, xx, yy) in enumerate(series):
        c = colors[i % len(colors)]
        points = " ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y in zip(xx, yy))
        parts.append(f'<polyline points="{points}" fill="none" stroke="{c}" stroke-width="1.5"/>')
        parts.append(f'<text x="{left + 10}" y="{top + 14 + 14 * i}" fill="{c}">{label}</text>')
    parts.append("</svg>")
    path.write_text("\n".join(parts) + "\n")


def spread(values, unit: str = "", percent: bool = False) -> str:
    """`mean ± std (n runs)` over the runs that reached the figure, as the
    project's study reports it."""
    have = [v for v in values if v is not None]
    if not have:
        return f"never ({len(values)} runs)"
    k = 100.0 if percent else 1.0
    m, s = k * float(np.mean(have)), k * float(np.std(have))
    text = f"{m:.0f} ± {s:.0f}{' %' if percent else unit}"
    if percent:
        return text
    runs = f"{len(have)} of {len(values)} runs; the others never" if len(have) < len(values) else f"{len(values)} runs"
    return f"{text} ({runs})"


# The rows of the comparison: label, what the thesis reports, and the row of
# `host-trainer demo`'s summary (out/demo/summary.md) with the same figure.
ROWS = [
    ("Cartesian: the imitation", "goes in, off the center"),
    ("Cartesian, no perturbation: rollouts to first success", "—"),
    ("Cartesian, no perturbation: rollouts to constant success", "60–80"),
    ("Cartesian coupling: rollouts to converge (test return within 5 % of final)", "600–800"),
    ("Cartesian coupling: learned beats hand-tuned (test return) after", "< 50 rollouts"),
    ("Cartesian: success at 1× σ, held-out perturbations: none / hand-tuned / learned", "hand-tuned copes with small perturbations"),
    ("Cartesian: success at 2× σ, held-out perturbations: none / hand-tuned / learned", "learned works at 2× σ"),
]


def shown(path: pathlib.Path) -> str:
    """`path` relative to the repository when inside it."""
    try:
        return str(path.resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def project_figures(summary: pathlib.Path) -> dict[str, str]:
    """The `ours` column of `host-trainer demo`'s summary table, by row."""
    figures = {}
    if summary.is_file():
        for line in summary.read_text().splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) == 3:
                figures[cells[0]] = cells[2]
    return figures


def table(runs: list[dict], summary: pathlib.Path) -> str:
    n = len(runs)
    imitation_in = sum(r["imitation"]["success"] for r in runs)
    imitation = "misses" if imitation_in == 0 else f"goes in ({imitation_in} of {n} runs)" if imitation_in < n else "goes in"
    misses = [r["imitation"]["miss"] for r in runs if r["imitation"]["miss"] is not None]
    if misses:
        imitation += f", {1000 * float(np.mean(misses)):.0f} mm off the center at the rim"

    def rates(scale):
        cells = [spread([r["held_out"][f"{c}@{scale:g}"]["success"] for r in runs], percent=True) for c in ("none", "hand-tuned", "learned")]
        return " / ".join(cells) + f" ({n} runs × {runs[0]['held_out'][f'none@{scale:g}']['trials']} states)"

    ours = [
        imitation,
        spread([r["first_success"] for r in runs]),
        spread([r["constant_success"] for r in runs]),
        spread([r["converged_after"] for r in runs]),
        spread([r["beats_hand_tuned_after"] for r in runs]),
        rates(1.0),
        rates(2.0),
    ]
    project = project_figures(summary)
    if not project:
        # Without `host-trainer demo`'s summary there is nothing to compare with.
        lines = ["| result | thesis | MuJoCo (`mujoco_ball_in_cup.py`) |", "|---|---|---|"]
        lines += [f"| {label} | {thesis} | {mine} |" for (label, thesis), mine in zip(ROWS, ours)]
        return "\n".join(lines) + f"\n\n(`host-trainer demo` writes {shown(summary)} for a column from our own simulator.)\n"
    lines = [
        "| result | thesis | our simulator (`host-trainer demo`) | MuJoCo (`mujoco_ball_in_cup.py`) |",
        "|---|---|---|---|",
    ]
    for (label, thesis), mine in zip(ROWS, ours):
        lines.append(f"| {label} | {thesis} | {project.get(label, 'not in the summary')} | {mine} |")
    return "\n".join(lines) + "\n"


def mean_curve(curves: list[list]) -> tuple[list, list, list]:
    """The runs' curves averaged point by point (they share their x values)."""
    length = min(len(c) for c in curves)
    xs = [curves[0][i][0] for i in range(length)]
    values = [float(np.mean([c[i][1] for c in curves])) for i in range(length)]
    success = [float(np.mean([c[i][2] for c in curves])) for i in range(length)]
    return xs, values, success


def figures(runs: list[dict], out: pathlib.Path) -> list[pathlib.Path]:
    n = len(runs)
    xs, ret, success = mean_curve([r["shape_curve"] for r in runs])
    shape = out / "shape-curve.svg"
    svg_curves(shape, f"MuJoCo: PoWER on the shape, mean policy ({n} runs)", "rollouts", "return (eq. 4.18, alpha 100) / success",
               [("return", xs, ret), ("success rate", xs, success)])
    xs, ret, success = mean_curve([r["coupling_curve"] for r in runs])
    # The hand-tuned start is the curve's first point (rollout 0).
    coupling = out / "coupling-curve.svg"
    svg_curves(coupling, f"MuJoCo: PoWER on the coupling, test set at 1x sigma ({n} runs)", "rollouts",
               "test return (alpha 10^4) / success", [("test return", xs, ret), ("test success rate", xs, success)],
               baseline=("hand-tuned start", ret[0]))
    return [shape, coupling]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a few rollouts of every stage: checks the machinery, no result")
    parser.add_argument("--runs", type=int, default=None, help="runs of the whole pipeline, seeds seed..seed+runs-1 (default 4, quick 1)")
    parser.add_argument("--jobs", type=int, default=None, help="runs in parallel (default min(runs, 2))")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=pathlib.Path, default=None, help="default target/mujoco (quick: target/mujoco/quick)")
    parser.add_argument("--latency", type=float, default=VISION_LATENCY, help="vision latency, s (whole ms)")
    parser.add_argument("--compare", type=pathlib.Path, default=REPO / "out" / "demo" / "summary.md",
                        help="`host-trainer demo`'s summary, for the comparison column")
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args(argv)
    cfg = Config.quick() if args.quick else Config()
    cfg.latency = args.latency
    # Four runs take as long as three on two cores.
    runs = args.runs or (1 if args.quick else 4)
    jobs = args.jobs or min(runs, 2)
    if runs < 1 or jobs < 1:
        parser.error("--runs and --jobs must be at least 1")
    out = args.out or (REPO / "target" / "mujoco" / ("quick" if args.quick else ""))
    out.mkdir(parents=True, exist_ok=True)
    # The model as MuJoCo reads it, to open in its viewer (`python -m mujoco.viewer`).
    (out / "model.xml").write_text(mjcf())
    started = time.perf_counter()
    seeds = list(range(args.seed, args.seed + runs))
    if jobs == 1:
        results = [one_run(s, cfg, out, args.verbose) for s in seeds]
    else:
        import multiprocessing

        # Fresh interpreters, not forks: the package's Rust code may hold
        # threads, which a fork would not carry over.
        with multiprocessing.get_context("spawn").Pool(jobs) as pool:
            results = pool.starmap(one_run, [(s, cfg, out, args.verbose) for s in seeds])
    elapsed = time.perf_counter() - started
    text = table(results, args.compare)
    rollouts = sum(r["rollouts"] for r in results)
    footer = (
        f"\n{runs} run(s), {rollouts} MuJoCo rollouts, in {elapsed:.1f} s ({jobs} in parallel); "
        f"worst tracking error {1000 * max(r['worst_tracking_error'] for r in results):.1f} mm, "
        f"{100 * np.mean([r['saturated_fraction'] for r in results]):.2f} % of ticks at a force limit\n"
    )
    command = " ".join(["python python/examples/mujoco_ball_in_cup.py", *(sys.argv[1:] if argv is None else argv)])
    (out / "results.md").write_text(f"```text\n$ {command}\n```\n\n{text}{footer}")
    (out / "results.json").write_text(to_json({"config": dataclasses.asdict(cfg), "runs": results, "seconds": elapsed}))
    drawn = figures(results, out)
    print(text + footer + f"wrote {shown(out / 'results.md')}, {shown(out / 'results.json')}, " + ", ".join(shown(p) for p in drawn))
    return 0


if __name__ == "__main__":
    sys.exit(main())
