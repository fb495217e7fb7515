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
import os
import pathlib
import sys
import time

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
# Motor force limits, N. The bundled swing needs at most about 20 N on x and
# 25 N on z (its 0.6 m yank in 0.25 s accelerates the cup by 55 m/s^2); the
# limits leave room for learned and coupled motions but do bind on wild
# exploratory ones, which is what a force limit is for.
FORCE_LIMIT = {"x": 60.0, "y": 40.0, "z": 40.0}
STAGE_DAMPING = 2.0  # N s/m, viscous friction of each axis, unknown to the controller
# Where the stage holds the cup at the start (world frame, m): high enough for
# the ball to hang free above the floor.
CUP_HOME = (0.0, 0.0, 1.0)
# PD gains of the tracking controller: 10 Hz bandwidth, critically damped, a
# tenth of the 500 Hz control rate.
TRACKING_OMEGA = 2.0 * math.pi * 10.0
KP = TRACKING_OMEGA**2
KD = 2.0 * TRACKING_OMEGA
# Vision (the thesis's 200 Hz stereo blob tracker, §4.1.1): the latency is
# ours, two frames' worth for exposure, blob detection and triangulation.
VISION_RATE = 200.0
VISION_LATENCY = 0.010
# Contact: MuJoCo's soft contacts with a low damping ratio, so the ball
# bounces off the wall like wood on wood (restitution about 0.5, as the
# project's reflection factor 1.5 of eq. 4.12 gives).
CONTACT_SOLREF = "0.004 0.22"
# The string's length limit, as stiff as 1 kHz steps allow (time constant two
# steps) and critically damped, so the taut string neither rings nor stretches
# by more than a few millimetres under the yank.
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
        mujoco.mj_fullM(m, self.data, full)
        self.mass = np.diag(full)[self.stage].copy()
        self.gravity_load = self.data.qfrc_bias[self.stage].copy()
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

    def forces(self, position, velocity, acceleration) -> np.ndarray:
        """PD plus feedforward, the stage's version of an operational-space
        law: F = M (a_d + Kp (x_d - x) + Kd (v_d - v)) + gravity, saturated."""
        d = self.data
        f = self.mass * (acceleration + KP * (position - d.qpos[:3]) + KD * (velocity - d.qvel[:3]))
        f += self.gravity_load
        return np.clip(f, -self.limit, self.limit)

    def tick(self, position, velocity, acceleration):
        """One 2 ms control tick: forces from the desired state, held over
        the physics steps. Returns the forces and, if the ball's center came
        down through the rim plane during the tick, its (x, y) offset from the
        cup's axis there."""
        d = self.data
        f = self.forces(position, velocity, acceleration)
        d.ctrl[:] = f
        crossing = None
        for _ in range(SUBSTEPS):
            before = d.qpos[self.ball_q + 2] - CUP_HOME[2] - d.qpos[2]
            mujoco.mj_step(self.model, d)
            self.step_index += 1
            p, v = self.relative()
            self.vision.record(self.step_index, p, v)
            if crossing is None and before > CUP_DEPTH >= p[2]:
                crossing = (float(p[0]), float(p[1]))
        return f, crossing

    def inside(self) -> bool:
        p, _ = self.relative()
        return math.hypot(p[0], p[1]) < CUP_RADIUS and 0.0 < p[2] < CUP_DEPTH

    def string_length(self) -> float:
        return float(self.data.ten_length[self.string])


def run(world: World, source, ticks: int, alpha: float, offset=(0.0, 0.0), velocity=(0.0, 0.0), record=False) -> Rollout:
    """One rollout: `source.tick(observation)` gives the desired cup position,
    velocity and acceleration (relative to home) every 2 ms; the reward is
    eq. 4.18 at the first downward rim crossing."""
    world.reset(offset, velocity)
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
        pos, vel, acc = (np.asarray(a, dtype=float) for a in source.tick(observation))
        worst_error = max(worst_error, float(np.max(np.abs(world.data.qpos[:3] - pos))))
        force, crossing = world.tick(pos, vel, acc)
        if np.any(np.abs(force) >= world.limit):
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
