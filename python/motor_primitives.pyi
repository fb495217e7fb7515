"""Dynamic motor primitives (Kober 2008) on the project's Rust core.

Every tick is the deployed firmware-core tick, imitation is the trainer's
locally weighted regression, the learners are the trainer's. Equations are
cited by their numbers in Kober, *Reinforcement Learning for Motor
Primitives* (2008).
"""

from os import PathLike
from typing import Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Float64Array = npt.NDArray[np.float64]
Observation = Tuple[ArrayLike, ArrayLike]

class Policy:
    """A motor-primitive policy: one transformation system per dof (eq. 3.3,
    3.4) whose forcing term is a weighted sum of normalized Gaussian kernels
    of the phase (eq. 3.5, 3.6), optionally perceptually coupled to an
    external variable through the expected external state and the gains
    kappa, delta (eq. 3.12, 3.13). Always valid: setters that would break it
    raise ValueError and change nothing."""

    @staticmethod
    def load(path: Union[str, PathLike[str]]) -> Policy:
        """Reads a policy file (JSON, as host-trainer writes). OSError if it
        cannot be read, ValueError if it is not a valid policy."""
    def save(self, path: Union[str, PathLike[str]]) -> None:
        """Writes the policy file; numbers round-trip bit for bit."""
    @staticmethod
    def from_json(text: str) -> Policy: ...
    def to_json(self) -> str: ...
    def to_image(self) -> bytes:
        """The postcard policy image the core's upload carries."""
    @staticmethod
    def from_image(image: bytes, names: Optional[Sequence[str]] = None) -> Policy: ...
    @property
    def dofs(self) -> int: ...
    @property
    def kernels(self) -> int:
        """Shape kernels per system (eq. 3.5)."""
    @property
    def coupling_kernels(self) -> int:
        """Coupling kernels per dof (eq. 3.13), 0 when uncoupled."""
    @property
    def ext_dims(self) -> int: ...
    @property
    def duration(self) -> float:
        """Nominal duration 0.5/tau, seconds."""
    @property
    def ticks(self) -> int:
        """2 ms control ticks covering the duration, plus the start."""
    @property
    def names(self) -> list[str]: ...
    @property
    def external_names(self) -> list[str]: ...
    @property
    def constants(self) -> dict[str, float]:
        """alpha_g, beta_g, alpha_z, tau (1/s), dt (s) of eq. 3.3 and the canonical system."""
    @property
    def exploration(self) -> Optional[Tuple[int, float]]:
        """A learner candidate's per-step exploration (seed, sigma), else None."""
    weights: Float64Array
    """Shape weights w of eq. 3.5, (dofs, kernels); settable."""
    goals: Float64Array
    """Goals g of eq. 3.3, (dofs,); settable."""
    starts: Float64Array
    """Start positions, (dofs,); settable."""
    amplitudes: Float64Array
    """Amplitude modifiers a of eq. 3.3, (dofs,); settable."""
    start_velocities: Float64Array
    """Start velocities (unit/s), (dofs,): 0 at rest, the demonstration's
    initial velocity when it starts moving; settable."""
    final_velocities: Float64Array
    """Final (goal) velocities (unit/s), (dofs,): 0 for a fixed goal, else the
    velocity the goal moves with (Mülling et al. 2013), so the movement passes
    its goal at the nominal duration 1/(2 tau) at that speed; settable."""
    kappa: Float64Array
    """Position coupling gains of eq. 3.13, (dofs, coupling_kernels, ext_dims); settable."""
    delta: Float64Array
    """Velocity coupling gains of eq. 3.13, (dofs, coupling_kernels, ext_dims); settable."""
    def core(self) -> Core:
        """One controller running this policy (with a candidate's exploration)."""
    def rollout(self) -> dict[str, Float64Array]:
        """Open loop over the nominal duration: t (n,), pos, vel, acc (n, dofs);
        bit-identical to `host-trainer rollout`."""
    def copy(self) -> Policy: ...
    def __eq__(self, other: object) -> bool: ...

class Core:
    """One controller: the firmware-core tick at 500 Hz (eq. 3.1-3.6,
    3.12, 3.13, integrated by semi-implicit Euler, eq. 4.13)."""

    def reset(self, start: Optional[ArrayLike] = None) -> None:
        """Back to phase 1, every dof at rest at `start` (dofs,) or at the
        policy's start; a candidate's noise starts over from its seed."""
    def tick(
        self, observation: Optional[Observation] = None
    ) -> Tuple[Float64Array, Float64Array, Float64Array]:
        """One 2 ms tick: desired (pos, vel, acc), each (dofs,). `observation`
        is (position, velocity) of the external variable, each (ext_dims,);
        non-finite values count as missing (the last deviation is held)."""
    def expected_external(self) -> Tuple[Float64Array, Float64Array]:
        """The expected external state (y-bar, its velocity) of eq. 3.12."""
    @property
    def phase(self) -> float:
        """Phase z of the coming tick (eq. 3.1)."""
    @property
    def tick_count(self) -> int: ...
    @property
    def ticks(self) -> int: ...
    @property
    def dofs(self) -> int: ...
    @property
    def ext_dims(self) -> int: ...

class Learner:
    """A learner of chapter 2 asked and told one candidate at a time:
    "power" (Alg. 2.5), "enac" (Alg. 2.3), "vpg" (Alg. 2.2), "fdg"
    (Alg. 2.1), "rwr" (Alg. 2.4), "cmaes", "pibb". With `task`, the settings
    tuned for it and its reward transform (as `host-trainer learn`)."""

    def __init__(
        self,
        algorithm: Literal["power", "enac", "vpg", "fdg", "rwr", "cmaes", "pibb"],
        policy: Policy,
        params: Union[Sequence[str], str, None] = None,
        sigma: Optional[float] = None,
        seed: int = 1,
        task: Optional[Task] = None,
        batch: Optional[int] = None,
        learning_rate: Optional[float] = None,
        memory: Optional[int] = None,
        adapt_variance: Optional[bool] = None,
        decay: Optional[float] = None,
        reward_transform: Optional[Literal["none", "exp"]] = None,
        remember_initial: Optional[bool] = None,
        fisher_step: Optional[bool] = None,
        baseline: Optional[Literal["optimal", "mean", "none"]] = None,
        window: Optional[int] = None,
        covariance: Optional[str] = None,
    ) -> None:
        """`params`: kinds learned, any of "weights", "goals", "amplitudes",
        "kappa", "delta", "coupling", "diagonal", "physical" (default weights).
        `remember_initial` (PoWER): the start also runs unexplored in the
        first batch, so the first update cannot throw it away. `window`
        (PoWER): the `memory` best of only the last `window` rollouts are
        reused (0: the best ever seen). `adapt_variance` (PoWER): σ per dof
        and kind from the remembered rollouts' explorations as drawn.
        `fisher_step` (VPG): each parameter's step divided by its Fisher
        information `F_nn = Σ_t φ_n(t)² / σ²`. `baseline` (eNAC, VPG):
        "optimal" (the algorithm's own: eNAC's fitted constant, VPG's
        per-parameter optimal baseline), "mean" (the batch's mean return) or
        "none". `covariance` (PoWER): the exploration's covariance, as
        `host-trainer learn --covariance`: "off" (σ fixed, Alg. 2.5),
        "quadratic" (shaped by a quadratic model of the recent returns; the
        tuned choice on reach and via-point), "full:RATE" or "shape:RATE"
        (learned from the remembered rollouts), optionally then ":rank"."""
    def ask(self) -> Policy:
        """The next candidate, carrying its own exploration."""
    def tell(self, candidate: Policy, rewards: Union[ArrayLike, float]) -> None:
        """Per-tick rewards (reward-to-go Q(t) of Alg. 2.5 is computed
        inside) or the return as a float; updates once the batch is told."""
    @property
    def mean(self) -> Policy:
        """The current mean policy."""
    @property
    def batch(self) -> int: ...
    @property
    def algorithm(self) -> str: ...
    @property
    def settings(self) -> dict[str, Union[float, int, bool, str]]: ...
    @staticmethod
    def algorithms() -> list[str]: ...

class Task:
    """A built-in simulated task (reach, via-point, swing-up, ball-in-cup,
    ball-in-cup-joint; thesis section 4.2-4.5), the core in the loop at
    500 Hz with the 200 Hz vision model."""

    def __init__(
        self,
        name: str,
        alpha: Optional[float] = None,
        tracking: Optional[Literal["ideal", "realistic"]] = None,
    ) -> None:
        """`alpha`: eq. 4.18's reward scaling of the ball-in-cup tasks;
        `tracking`: their plant, "realistic" (default: the WAM's controller
        and rigid-body dynamics at 1 kHz, as `--tracking`) or "ideal"; a
        plant for a task without an arm is a ValueError."""
    @property
    def name(self) -> str: ...
    @property
    def tracking(self) -> str:
        """The plant: "ideal" or "realistic"."""
    @property
    def summary(self) -> str: ...
    @property
    def dof_names(self) -> list[str]: ...
    @property
    def ext_dims(self) -> int: ...
    @property
    def duration(self) -> float: ...
    @property
    def ticks(self) -> int: ...
    @property
    def reward_transform(self) -> str: ...
    def initial_policy(self) -> Policy:
        """The policy `host-trainer learn` starts from without --init."""
    def rollout(
        self, policy: Policy, seed: int = 0, perturbation_scale: float = 1.0
    ) -> Tuple[float, Optional[bool], dict[str, Float64Array]]:
        """(return, success, trace): the summed per-tick rewards, success
        where the task has one, and every tick's columns."""

def imitate(
    t: ArrayLike,
    y: ArrayLike,
    names: Optional[Sequence[str]] = None,
    kernels: Union[int, Literal["auto"], None] = 31,
    ext: Optional[ArrayLike] = None,
    coupling_kernels: int = 13,
    ext_names: Optional[Sequence[str]] = None,
    derivative_window: Union[int, Literal["auto"], None] = None,
    fit: Literal["lwr", "global", "auto"] = "lwr",
    final_velocity: bool = False,
) -> Policy:
    """A policy fitted to a demonstration: by locally weighted regression
    (fit="lwr", eq. 3.7-3.9 on the forcing term of eq. 3.3), one regularised
    least-squares fit of all kernels (fit="global"), or the better of the two
    by cross-validation (fit="auto"); t (n,), y (n,) or (n, dofs), ext (n,)
    or (n, k). kernels="auto" cross-validates the kernel count;
    derivative_window="auto" the derivative filter's half-width.
    final_velocity=True: a movement that ends moving (a hit, a throw) gets a
    goal that moves with its final velocity instead of coming to rest."""

def evaluate(
    task: Task,
    policy: Policy,
    trials: int = 200,
    perturbation_scale: float = 2.0,
    seed: int = 9,
) -> Tuple[Optional[float], Optional[Tuple[float, float]], Float64Array]:
    """(success rate, 95 % Wilson interval, returns) on held-out perturbations."""

def tasks() -> list[str]: ...
def rollout_seed(seed: int, number: int) -> int:
    """The environment seed of training rollout `number` of a run with `seed`."""
