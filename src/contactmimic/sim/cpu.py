"""The CPU backend: N worlds of one model on the MuJoCo C engine, stepped on a thread pool.

Built on ``mujoco.batch.Batch`` (MuJoCo 4), which keeps each world as a state row, runs ``mj_step``
on a persistent pool of native threads with the GIL released, and gives each world its own copy of
any model field we expand (damping, friction, masses) without recompiling. We measured it against
``mujoco.rollout.Rollout`` and a Python thread pool over ``mj_step`` (``contactmimic bench sim``
reports all three) and kept it because it was the fastest; see docs/benchmarks.md.

State tensors are zero-copy torch views of the batch's state rows; ``sensordata`` is copied into
one preallocated tensor per step (the batch's output array is read-only).
"""

from __future__ import annotations

import logging
import time

import mujoco
import numpy as np
import torch
from mujoco import batch as mj_batch

from contactmimic.errors import check
from contactmimic.sim.backend import PhysicsBackend, SimCfg, WorldParam, as_param

log = logging.getLogger(__name__)

# mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC are consecutive: one slice reads all three counters
_INSTABILITY_WARNINGS = slice(int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQACC) + 1)
assert _INSTABILITY_WARNINGS.stop - _INSTABILITY_WARNINGS.start == 3
assert int(mujoco.mjtWarning.mjWARN_BADQVEL) == _INSTABILITY_WARNINGS.start + 1


class CpuBackend(PhysicsBackend):
    """``cfg.num_envs`` worlds of ``model`` (copied; the caller's model is never modified)."""

    def __init__(self, model: mujoco.MjModel, cfg: SimCfg) -> None:
        check(cfg.backend == "cpu", f"CpuBackend needs sim.backend='cpu', got {cfg.backend!r}.")
        super().__init__(model, cfg)
        model = self.model
        self.device = torch.device("cpu")
        self._batch = mj_batch.Batch(model, cfg.num_envs, cfg.num_threads)
        self._stage = int(mujoco.mjtStage.mjSTAGE_ACC if cfg.refresh_sensors else mujoco.mjtStage.mjSTAGE_NONE)
        self._flags = None
        """(num_envs,) live per-world ``opt.disableflags`` when sensors are skipped on the early substeps."""
        if not cfg.sensors_every_substep and self.decimation > 1 and model.nsensor:
            self._flags = self._batch.expand("opt.disableflags")
            self._flags_on = self._flags.copy()
            self._flags_off = self._flags_on | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self._qpos_np = self._batch.bind("qpos")
        self._qvel_np = self._batch.bind("qvel")
        self._ctrl_np = self._batch.bind("ctrl")
        self._sensordata_out = self._batch.bind("sensordata")
        self.qpos = torch.from_numpy(self._qpos_np)
        self.qvel = torch.from_numpy(self._qvel_np)
        self.ctrl = torch.from_numpy(self._ctrl_np)
        self.sensordata = torch.zeros(cfg.num_envs, model.nsensordata, dtype=torch.float64)
        self._sensordata_np = self.sensordata.numpy()
        self._default_key = 0 if model.nkey > 0 else -1
        self._num_diverged = 0
        self.physics_seconds = 0.0
        """Wall time spent inside MuJoCo's batched step so far (benchmarks split env time with it)."""
        self._batch.reset(stage=int(mujoco.mjtStage.mjSTAGE_NONE))
        self._default_row = self._batch.state[0].copy() if model.nmocap == 0 else None
        """(nstate,) the state row a reset to the model's defaults writes (time 0, no warm start, no
        applied forces): ``reset`` copies it instead of calling ``Batch.reset``, whose hand-off to the
        thread pool cost ~150 us a step for the 2-3 worlds a falling policy resets. None with mocap
        bodies, whose default poses follow ``body_pos``, which may differ per world."""
        self._batch.reset(keyframe=self._default_key)
        self._ctrl_np[:] = 0.0
        self._batch.forward()
        self._warnings_seen = self._instability_counts()
        self._refresh_sensordata()

    # -- stepping ---------------------------------------------------------------------------------

    def step(self) -> torch.Tensor:
        failed = np.zeros(self.num_envs, dtype=bool)
        start = time.perf_counter()
        if self._flags is None:
            self._substeps(self.decimation, self._stage, failed)
        else:  # sensors do not act on the dynamics: only the last substep's are ever read
            self._flags[:] = self._flags_off
            try:
                self._substeps(self.decimation - 1, int(mujoco.mjtStage.mjSTAGE_NONE), failed)
            finally:
                self._flags[:] = self._flags_on
            self._substeps(1, self._stage, failed)
        self.physics_seconds += time.perf_counter() - start
        diverged = failed | self._find_diverged()
        if diverged.any():
            ids = np.flatnonzero(diverged).astype(np.int32)
            self._num_diverged += len(ids)
            log.info("resetting %d diverged world(s): %s", len(ids), ids[:8].tolist())
            self._batch.reset(ids, keyframe=self._default_key)
            self._ctrl_np[ids] = 0.0
            self._batch.forward(ids)
            self._warnings_seen = self._instability_counts()
        self._refresh_sensordata()
        return torch.from_numpy(diverged)

    def _substeps(self, nstep: int, stage: int, failed: np.ndarray) -> None:
        try:
            self._batch.step(nstep=nstep, stage=stage)
        except mj_batch.SimulationError as err:  # MuJoCo raised in some worlds; the rest stepped
            failed[err.ids] = True
            log.warning("MuJoCo raised in %d world(s): %s", len(err.ids), err)

    def _find_diverged(self) -> np.ndarray:
        """Worlds MuJoCo flagged (bad qpos/qvel/qacc: it auto-resets those silently), or whose
        state is non-finite or beyond ``max_abs_qvel``."""
        counts = self._instability_counts()
        flagged = (counts != self._warnings_seen).any(axis=1)
        self._warnings_seen = counts
        # one reduction per array; a NaN or inf anywhere in a row makes its sum non-finite
        bad = ~np.isfinite(self._qpos_np.sum(axis=1) + self._sensordata_out.sum(axis=1))
        bad |= ~(np.abs(self._qvel_np).max(axis=1) <= self.cfg.max_abs_qvel)  # NaN fails <=
        return flagged | bad

    def _instability_counts(self) -> np.ndarray:
        return self._batch.warning[:, _INSTABILITY_WARNINGS, 1].copy()  # (num_envs, 3)

    def _refresh_sensordata(self) -> None:
        np.copyto(self._sensordata_np, self._sensordata_out)

    # -- resets -----------------------------------------------------------------------------------

    def reset(
        self, env_ids: torch.Tensor, *, qpos: torch.Tensor, qvel: torch.Tensor, ctrl: torch.Tensor | None = None
    ) -> None:
        ids = _as_ids(env_ids, self.num_envs)
        if ids.size == 0:
            return
        n = len(ids)
        check(
            tuple(qpos.shape) == (n, self.model.nq),
            f"reset: qpos must have shape ({n}, {self.model.nq}), got {tuple(qpos.shape)}.",
        )
        check(
            tuple(qvel.shape) == (n, self.model.nv),
            f"reset: qvel must have shape ({n}, {self.model.nv}), got {tuple(qvel.shape)}.",
        )
        qpos_np, qvel_np = qpos.detach().cpu().double().numpy(), qvel.detach().cpu().double().numpy()
        check(bool(np.isfinite(qpos_np).all() and np.isfinite(qvel_np).all()), "reset: qpos and qvel must be finite.")
        if self._default_row is not None:
            self._batch.state[ids] = self._default_row  # = Batch.reset(ids, stage=mjSTAGE_NONE)
        else:
            self._batch.reset(ids, stage=int(mujoco.mjtStage.mjSTAGE_NONE))
        self._qpos_np[ids] = qpos_np
        self._qvel_np[ids] = qvel_np
        self._ctrl_np[ids] = 0.0 if ctrl is None else ctrl.detach().cpu().double().numpy()
        self._batch.forward(ids)
        self._warnings_seen[ids] = self._instability_counts()[ids]
        self._refresh_sensordata()

    def add_velocity(self, env_ids: torch.Tensor, delta_qvel: torch.Tensor) -> None:
        ids = _as_ids(env_ids, self.num_envs)
        if ids.size == 0:
            return
        delta = delta_qvel.detach().cpu().double().numpy()
        check(
            delta.shape == (len(ids), self.model.nv),
            f"add_velocity: delta_qvel must have shape ({len(ids)}, {self.model.nv}), got {delta.shape}.",
        )
        check(bool(np.isfinite(delta).all()), "add_velocity: delta_qvel must be finite.")
        # a batch that is not persistent starts every step from the state rows alone (mj_step's own
        # forward pass), so the new velocities act from the next step with no forward call here; one
        # (stage VEL) would also refresh the batch's outputs half-way, position and velocity sensors
        # new and contact forces old, which the next reset's sensor copy would then pass on
        self._qvel_np[ids] += delta

    # -- per-world parameters ---------------------------------------------------------------------

    def get_param(self, param: WorldParam) -> torch.Tensor:
        param = as_param(param)
        values = self._batch.expanded(param.value)
        if values is None:
            template = getattr(self.model, param.value)
            values = np.broadcast_to(template, (self.num_envs, *template.shape))
        return torch.from_numpy(np.array(values))

    def set_param(
        self, param: WorldParam, values: torch.Tensor, *, env_ids: torch.Tensor, index: torch.Tensor | None = None
    ) -> None:
        param = as_param(param)
        ids = _as_ids(env_ids, self.num_envs)
        if ids.size == 0:
            return
        field = self._batch.expand(param.value)  # (num_envs, *field_shape), live
        values_np = torch.as_tensor(values).detach().cpu().double().numpy()
        check(bool(np.isfinite(values_np).all()), f"set_param({param.name}): values must be finite.")
        if index is None:
            field[ids] = values_np
        else:
            idx = torch.as_tensor(index).cpu().numpy().astype(np.int64)
            check(
                idx.ndim == 1 and bool(((idx >= 0) & (idx < field.shape[1])).all()),
                f"set_param({param.name}): index must be 1-D in [0, {field.shape[1]}).",
            )
            field[ids[:, None], idx[None, :]] = values_np
        if param.needs_set_const:
            self._batch.set_const(ids)

    @property
    def num_diverged(self) -> int:
        return self._num_diverged

    def close(self) -> None:
        self._batch = None


def _as_ids(env_ids: torch.Tensor | np.ndarray, num_envs: int) -> np.ndarray:
    """Sorted unique int32 world ids; a bool mask of shape (num_envs,) is accepted too."""
    ids = torch.as_tensor(env_ids).detach().cpu()
    if ids.dtype == torch.bool:
        check(tuple(ids.shape) == (num_envs,), f"an env mask must have shape ({num_envs},).")
        ids = torch.nonzero(ids).flatten()
    ids_np = np.unique(ids.numpy().astype(np.int64))
    check(
        ids_np.size == 0 or (ids_np[0] >= 0 and ids_np[-1] < num_envs),
        f"env ids must be in [0, {num_envs}), got {ids_np.tolist()[:8]}.",
    )
    return ids_np.astype(np.int32)
