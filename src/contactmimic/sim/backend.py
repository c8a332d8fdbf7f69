"""The physics-backend contract: N worlds of one compiled model, stepped in bulk.

Every backend (the MuJoCo C engine on CPU threads, ``sim/cpu.py``; MuJoCo Warp, ``sim/warp.py``) owns ``num_envs``
worlds of one ``mujoco.MjModel`` and exposes their state as batched torch tensors. Env code talks
only to this interface, so a task runs unchanged on every backend.

Sensor timing follows ``mj_step``: after ``step()``, ``sensordata`` holds what MuJoCo computed
during the last physics substep, so contact forces are the forces that actually acted in it and
poses lag the state by one substep (``physics_dt``). With ``SimCfg.refresh_sensors`` the backend
runs ``mj_forward`` at the new state instead, at the cost of about one more substep per step.
"""

from __future__ import annotations

import copy
import enum
import os
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import mujoco
import torch

from contactmimic.errors import check, unknown_name


class WorldParam(enum.StrEnum):
    """Model parameters that may differ between worlds, set by event terms at reset.

    Values are the MjModel field each one lives in and whether ``mj_setConst`` must follow a write
    (masses and inertias change derived constants such as ``dof_invweight0``).
    """

    JOINT_DAMPING = "dof_damping"
    JOINT_FRICTIONLOSS = "dof_frictionloss"
    JOINT_ARMATURE = "dof_armature"
    GEOM_FRICTION = "geom_friction"
    BODY_MASS = "body_mass"
    BODY_INERTIA = "body_inertia"
    BODY_POS = "body_pos"
    """Position of a body in its parent (a fixed prop's placement: object removal moves it away)."""

    @property
    def needs_set_const(self) -> bool:
        return self in (WorldParam.BODY_MASS, WorldParam.BODY_INERTIA, WorldParam.JOINT_ARMATURE)


BACKENDS = ("cpu", "warp")
"""Physics backends ``SimCfg.backend`` may name."""


@dataclass(frozen=True)
class SimCfg:
    """How the worlds are simulated."""

    num_envs: int = 64
    """Number of parallel worlds."""
    decimation: int = 4
    """Physics substeps per control step."""
    num_threads: int = field(default_factory=lambda: os.cpu_count() or 1)
    """Worker threads for the CPU backend (the calling thread counts as one)."""
    backend: str = "cpu"
    """Which backend steps the worlds: 'cpu' (MuJoCo C engine on a thread pool) or 'warp' (MuJoCo
    Warp; the ``[gpu]`` extra)."""
    device: str = "cpu"
    """Torch device of the env's tensors: 'cpu' for the cpu backend; 'cuda', 'cuda:N' or 'cpu' (Warp's
    CPU device, slow: for checks) for the warp backend."""
    timestep: float | None = None
    """Physics timestep in seconds; None keeps the model's own."""
    refresh_sensors: bool = False
    """Run mj_forward after the substeps so sensordata describe the new state (costs ~1 substep)."""
    sensors_every_substep: bool = False
    """Compute sensors at every physics substep (MuJoCo's default) instead of only at the last, the
    only one whose sensordata is read; the dynamics and the sensordata are identical either way (the
    CPU backend; a wipe_whiteboard control step of 64 worlds took x0.6-0.85 the time without them)."""
    torch_threads: int | None = 1
    """Torch intra-op threads set when the env is built (None: leave torch's setting). Per-step
    tensors are tiny and gain nothing from threads, whose spinning takes cores from the physics
    threads: on 2 cores, 1 instead of 2 made env steps about 1.4x faster."""
    max_abs_qvel: float = 1e4
    """A world whose |qvel| exceeds this is treated as diverging and reset."""
    nconmax: int | None = None
    """Warp backend: contacts per world the buffers hold (None: 4x what the C engine finds at the
    default state, at least 64). An overflow raises rather than dropping contacts."""
    njmax: int | None = None
    """Warp backend: constraint rows per world (None: sized from ``nconmax`` and the default state)."""
    cuda_graph: bool = True
    """Warp backend on CUDA: capture the substep loop as a CUDA graph and replay it each step."""

    def __post_init__(self) -> None:
        check(self.num_envs >= 1, f"sim.num_envs must be >= 1, got {self.num_envs}.")
        check(self.decimation >= 1, f"sim.decimation must be >= 1, got {self.decimation}.")
        check(self.num_threads >= 1, f"sim.num_threads must be >= 1, got {self.num_threads}.")
        check(
            self.backend in BACKENDS,
            f"sim.backend must be one of {', '.join(map(repr, BACKENDS))}, got {self.backend!r}.",
        )
        check(
            self.device == "cpu" or self.backend != "cpu",
            f"sim.device must be 'cpu' for the cpu backend, got {self.device!r}.",
        )
        check(self.timestep is None or self.timestep > 0, f"sim.timestep must be > 0, got {self.timestep}.")
        check(
            self.torch_threads is None or self.torch_threads >= 1,
            f"sim.torch_threads must be >= 1 or None, got {self.torch_threads}.",
        )
        check(self.max_abs_qvel > 0, f"sim.max_abs_qvel must be > 0, got {self.max_abs_qvel}.")
        for name in ("nconmax", "njmax"):
            value = getattr(self, name)
            check(value is None or value >= 1, f"sim.{name} must be >= 1 or None, got {value}.")


class PhysicsBackend(ABC):
    """N worlds of one model. Tensors are views or buffers owned by the backend: read them after
    ``step()``/``reset()``; write ``ctrl`` (and ``qpos``/``qvel`` only through ``reset``)."""

    model: mujoco.MjModel
    num_envs: int
    decimation: int
    device: torch.device

    qpos: torch.Tensor
    """(num_envs, nq) joint positions."""
    qvel: torch.Tensor
    """(num_envs, nv) joint velocities."""
    ctrl: torch.Tensor
    """(num_envs, nu) actuator controls, applied at every substep of the next ``step()``."""
    sensordata: torch.Tensor
    """(num_envs, nsensordata) every sensor's output, one bulk array."""

    def __init__(self, model: mujoco.MjModel, cfg: SimCfg) -> None:
        """Keep a copy of ``model`` (the caller's is never modified) with ``cfg.timestep`` applied."""
        model = copy.copy(model)
        if cfg.timestep is not None:
            model.opt.timestep = cfg.timestep
        self.model = model
        self.cfg = cfg
        self.num_envs = cfg.num_envs
        self.decimation = cfg.decimation

    @property
    def physics_dt(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def step_dt(self) -> float:
        """Control period: ``decimation`` substeps."""
        return self.physics_dt * self.decimation

    @abstractmethod
    def step(self) -> torch.Tensor:
        """Advance every world by ``decimation`` substeps with the current ``ctrl``.

        Returns:
            (num_envs,) bool: worlds found non-finite or diverging during this step. They have
            already been put back to the model's default state, so nothing non-finite remains in
            the batch; the caller resets them properly (new episode) and counts them.
        """

    @abstractmethod
    def reset(
        self, env_ids: torch.Tensor, *, qpos: torch.Tensor, qvel: torch.Tensor, ctrl: torch.Tensor | None = None
    ) -> None:
        """Put worlds ``env_ids`` (sorted, unique) in the state ``qpos (n, nq)``, ``qvel (n, nv)``
        with controls ``ctrl (n, nu)`` (zero when None), and recompute their sensors."""

    @abstractmethod
    def add_velocity(self, env_ids: torch.Tensor, delta_qvel: torch.Tensor) -> None:
        """Add ``delta_qvel (n, nv)`` to the velocities of worlds ``env_ids`` mid-episode (a push):
        positions, controls and solver state stay; ``sensordata`` keeps the last step's values
        (the push acts from the next step on)."""

    @abstractmethod
    def get_param(self, param: WorldParam) -> torch.Tensor:
        """(num_envs, *field_shape) a copy of every world's value of ``param``."""

    @abstractmethod
    def set_param(
        self, param: WorldParam, values: torch.Tensor, *, env_ids: torch.Tensor, index: torch.Tensor | None = None
    ) -> None:
        """Write ``values`` into ``param`` of worlds ``env_ids``, at elements ``index`` of the
        field's first axis (all when None). ``values`` broadcasts to ``(n, len(index), ...)``."""

    @property
    @abstractmethod
    def num_diverged(self) -> int:
        """Worlds reset for divergence since construction."""

    @abstractmethod
    def close(self) -> None:
        """Release threads and buffers."""


def as_param(param: WorldParam | str) -> WorldParam:
    """``param`` as a WorldParam; a lower-case name ('joint_damping') is accepted too."""
    if isinstance(param, WorldParam):
        return param
    by_name = {p.name.lower(): p for p in WorldParam}
    if param in by_name:
        return by_name[param]
    raise unknown_name("world parameter", str(param), by_name)
