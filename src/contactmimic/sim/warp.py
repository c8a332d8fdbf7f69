"""The Warp backend: N worlds of one model on MuJoCo Warp, on a CUDA GPU or (slowly) Warp's CPU device.

Same contract as the CPU backend (``backend.PhysicsBackend``), so task code runs unchanged:

- **Zero-copy state.** ``qpos``, ``qvel``, ``ctrl`` and ``sensordata`` are ``wp.to_torch`` views of
  MuJoCo Warp's own arrays, float32 (MuJoCo Warp computes in single precision) on the torch device
  matching the Warp device. Env code writes ``ctrl`` in place and reads ``sensordata``; nothing is
  copied per step.
- **CUDA graphs.** On a CUDA device the ``decimation`` substeps are captured once as a graph and
  replayed each step (re-captured when a per-world parameter array is first expanded, since the
  graph holds array pointers). On the CPU device they run as plain launches.
- **Per-world parameters.** MuJoCo Warp indexes model fields as ``field[worldid % field.shape[0]]``:
  a field is shared (leading dim 1) until an event first writes it, then expanded to one row per
  world. Fields that ``set_const`` derives from masses, inertias and armature are expanded with them,
  so the derived constants are per world too.
- **Sensor timing** follows ``mj_step`` as in the CPU backend: ``sensordata`` comes from the forward
  pass of the last substep. Resets run one forward pass over all worlds (MuJoCo Warp has no per-world
  forward) and put back the untouched worlds' sensordata, so their timing is not disturbed.
- **Static geoms.** MuJoCo Warp computes the poses of geoms welded to the world once, when the data
  are made; a moved fixed prop (``WorldParam.BODY_POS``) has them recomputed here at the next reset.
- **Overflows are errors.** Contact and constraint buffers are sized per world (``SimCfg.nconmax``,
  ``SimCfg.njmax``; by default from a forward pass of the C engine at the model's default state, with
  headroom); MuJoCo Warp drops what does not fit, so an overflow raises, naming the setting to raise.

Model features MuJoCo Warp does not implement are found when the model is put on the device and
reported as a ``ConfigError`` naming the feature.
"""

from __future__ import annotations

import logging
import time

import mujoco
import numpy as np
import torch

from contactmimic import quat
from contactmimic.errors import ConfigError, check
from contactmimic.sim.backend import PhysicsBackend, SimCfg, WorldParam, as_param

log = logging.getLogger(__name__)

INSTALL_HINT = "install the GPU extra: pip install 'contactmimic[gpu]' (mujoco-warp, warp-lang)"

_DERIVED_FROM_INERTIA = ("body_subtreemass", "body_invweight0", "dof_invweight0", "tendon_invweight0", "actuator_acc0")
"""Model fields ``set_const`` recomputes from masses, inertias and armature (expanded with them)."""

_HEADROOM = 4
"""Default buffer sizes are this many times what MuJoCo Warp finds at the default state."""
_PROBE_NCONMAX, _PROBE_NJMAX = 4096, 4096
"""Buffers of the one-world probe that measures the default state's contacts and constraint rows."""


def import_warp():
    """``(warp, mujoco_warp)``, or a ConfigError saying how to install them."""
    try:
        import warp

        # before MuJoCo Warp's import initializes Warp: no banner, no line per compiled kernel module
        warp.config.quiet = True
        warp.config.log_level = max(warp.config.log_level, warp.LOG_WARNING)
        import mujoco_warp
    except ImportError as err:
        raise ConfigError(
            f"sim.backend='warp' needs MuJoCo Warp, which is not installed ({err}); {INSTALL_HINT}."
        ) from err
    return warp, mujoco_warp


def warp_device(device: str) -> str:
    """The Warp device for ``sim.device`` ('cpu', 'cuda' or 'cuda:N'), checked to exist."""
    wp, _ = import_warp()
    wp.init()
    check(
        device == "cpu" or device == "cuda" or device.startswith("cuda:"),
        f"sim.device must be 'cpu', 'cuda' or 'cuda:N' for the warp backend, got {device!r}.",
    )
    if device.startswith("cuda"):
        count = wp.get_cuda_device_count()
        check(
            count > 0,
            f"sim.device={device!r} but Warp sees no CUDA device; use sim.device='cpu' "
            "(Warp's CPU device, slow) or the cpu backend.",
        )
        suffix = device.partition(":")[2] or "0"
        check(
            suffix.isdigit() and int(suffix) < count,
            f"sim.device={device!r} but Warp sees {count} CUDA device(s): cuda:0..cuda:{count - 1}.",
        )
        index = int(suffix)
        return f"cuda:{index}"
    return "cpu"


def put_model(model: mujoco.MjModel):
    """``mujoco_warp.put_model`` with unsupported features reported as a ConfigError."""
    _, mjw = import_warp()
    try:
        return mjw.put_model(model)
    except NotImplementedError as err:
        raise ConfigError(
            f"MuJoCo Warp does not support a feature of this model: {err} "
            "Use sim.backend='cpu' for this task, or change the model."
        ) from err
    except ValueError as err:
        raise ConfigError(f"MuJoCo Warp cannot take this model: {err} Use sim.backend='cpu'.") from err


class WarpBackend(PhysicsBackend):
    """``cfg.num_envs`` worlds of ``model`` (copied; the caller's model is never modified)."""

    def __init__(self, model: mujoco.MjModel, cfg: SimCfg) -> None:
        check(cfg.backend == "warp", f"WarpBackend needs sim.backend='warp', got {cfg.backend!r}.")
        wp, mjw = import_warp()
        self._wp, self._mjw = wp, mjw
        self.wp_device = warp_device(cfg.device)
        """Warp's name of the device the worlds live on ('cuda:0', 'cpu')."""
        super().__init__(model, cfg)
        model = self.model
        self.device = torch.device(self.wp_device)
        self._default_key = 0 if model.nkey > 0 else -1
        nconmax, njmax = _buffer_sizes(model, self._default_key, cfg, self.wp_device)
        self.nconmax, self.njmax = nconmax, njmax
        with wp.ScopedDevice(self.wp_device):
            self._m = put_model(model)
            self._d = mjw.make_data(model, nworld=cfg.num_envs, nconmax=nconmax, njmax=njmax)
        self._m.opt.warn_overflow = 0  # overflows are checked here and raised as errors
        self.qpos = wp.to_torch(self._d.qpos)
        self.qvel = wp.to_torch(self._d.qvel)
        self.ctrl = wp.to_torch(self._d.ctrl)
        self.sensordata = wp.to_torch(self._d.sensordata)
        self._overflow = wp.to_torch(self._d.overflow)
        self._key_qpos = torch.as_tensor(
            model.key_qpos[0] if model.nkey else model.qpos0, dtype=torch.float32, device=self.device
        )
        self._key_qvel = torch.as_tensor(
            model.key_qvel[0] if model.nkey else np.zeros(model.nv), dtype=torch.float32, device=self.device
        )
        self._key_ctrl = torch.as_tensor(
            model.key_ctrl[0] if model.nkey else np.zeros(model.nu), dtype=torch.float32, device=self.device
        )
        self._static_geoms = _static_geoms(model)
        self._moved_static = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        self._num_diverged = 0
        self._graph = None
        self.physics_seconds = 0.0
        """Wall time spent in MuJoCo Warp's substeps so far (synchronized; benchmarks split env time with it)."""
        all_worlds = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        self._put_state(
            all_worlds,
            self._key_qpos.expand(self.num_envs, -1),
            self._key_qvel.expand(self.num_envs, -1),
            self._key_ctrl.expand(self.num_envs, -1),
        )

    # -- stepping ---------------------------------------------------------------------------------

    def step(self) -> torch.Tensor:
        start = time.perf_counter()
        with self._wp.ScopedDevice(self.wp_device):
            if self.wp_device.startswith("cuda") and self.cfg.cuda_graph:
                if self._graph is None:
                    with self._wp.ScopedCapture() as capture:
                        self._substeps()
                    self._graph = capture.graph
                self._wp.capture_launch(self._graph)
            else:
                self._substeps()
            self._wp.synchronize_device(self.wp_device)
        self.physics_seconds += time.perf_counter() - start
        self._check_overflow()
        diverged = self._find_diverged()
        if bool(diverged.any()):
            n = int(diverged.sum())
            self._num_diverged += n
            log.info("resetting %d diverged world(s): %s", n, torch.nonzero(diverged).flatten()[:8].tolist())
            self._put_state(
                diverged, self._key_qpos.expand(n, -1), self._key_qvel.expand(n, -1), self._key_ctrl.expand(n, -1)
            )
        return diverged

    def _substeps(self) -> None:
        for _ in range(self.decimation):
            self._mjw.step(self._m, self._d)
        if self.cfg.refresh_sensors:
            self._mjw.forward(self._m, self._d)

    def _find_diverged(self) -> torch.Tensor:
        """(num_envs,) bool: non-finite state or sensors, or |qvel| beyond ``max_abs_qvel``."""
        bad = ~torch.isfinite(self.qpos.sum(dim=1) + self.sensordata.sum(dim=1))
        return bad | ~(self.qvel.abs().amax(dim=1) <= self.cfg.max_abs_qvel)  # NaN fails <=

    def _check_overflow(self) -> None:
        if not bool(self._overflow.any()):
            return
        bits = int(np.bitwise_or.reduce(self._overflow.cpu().numpy()))
        kinds = [t.name for t in self._mjw.OverflowType if t.value and t.name != "ALL" and bits & int(t.value)]
        raise ConfigError(
            f"MuJoCo Warp ran out of buffer space ({', '.join(kinds) or bits}): contacts or constraints "
            f"were dropped. Raise sim.nconmax (now {self.nconmax} per world) or sim.njmax "
            f"(now {self.njmax} per world)."
        )

    # -- resets -----------------------------------------------------------------------------------

    def reset(
        self, env_ids: torch.Tensor, *, qpos: torch.Tensor, qvel: torch.Tensor, ctrl: torch.Tensor | None = None
    ) -> None:
        mask = self._as_mask(env_ids)
        n = int(mask.sum())
        if n == 0:
            return
        check(
            tuple(qpos.shape) == (n, self.model.nq),
            f"reset: qpos must have shape ({n}, {self.model.nq}), got {tuple(qpos.shape)}.",
        )
        check(
            tuple(qvel.shape) == (n, self.model.nv),
            f"reset: qvel must have shape ({n}, {self.model.nv}), got {tuple(qvel.shape)}.",
        )
        check(bool(torch.isfinite(qpos).all() and torch.isfinite(qvel).all()), "reset: qpos and qvel must be finite.")
        ctrl = torch.zeros(n, self.model.nu) if ctrl is None else ctrl
        self._put_state(mask, qpos, qvel, ctrl)

    def _put_state(self, mask: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor, ctrl: torch.Tensor) -> None:
        """Clear worlds ``mask`` (n of them), give them this state and recompute their sensors; the
        other worlds keep their state and sensordata."""
        wp, mjw = self._wp, self._mjw
        keep = ~mask
        saved = self.sensordata[keep].clone()
        with wp.ScopedDevice(self.wp_device):
            mjw.reset_data(self._m, self._d, reset=wp.from_torch(mask.contiguous(), dtype=wp.bool))
            self.qpos[mask] = qpos.to(self.device, torch.float32)
            self.qvel[mask] = qvel.to(self.device, torch.float32)
            self.ctrl[mask] = ctrl.to(self.device, torch.float32)
            moved = mask & self._moved_static
            if bool(moved.any()):
                mjw.kinematics(self._m, self._d)
                self._place_static_geoms(moved)
                self._moved_static &= ~moved
            mjw.forward(self._m, self._d)
            wp.synchronize_device(self.wp_device)
        self.sensordata[keep] = saved
        self._overflow.zero_()  # set only by the step that follows

    def _place_static_geoms(self, worlds: torch.Tensor) -> None:
        """Recompute the world poses of geoms welded to the world in ``worlds`` from their bodies'
        poses (MuJoCo Warp computes them only when the data are made)."""
        geoms, bodies = self._static_geoms
        if len(geoms) == 0:
            return
        wp = self._wp
        xpos = wp.to_torch(self._d.xpos)[worlds][:, bodies]  # (n, G, 3)
        xquat = wp.to_torch(self._d.xquat)[worlds][:, bodies]  # (n, G, 4) wxyz
        geom_pos = _rows(wp.to_torch(self._m.geom_pos), worlds)[:, geoms]
        geom_quat = _rows(wp.to_torch(self._m.geom_quat), worlds)[:, geoms]
        geom_xpos = wp.to_torch(self._d.geom_xpos)
        geom_xmat = wp.to_torch(self._d.geom_xmat)
        ids = torch.nonzero(worlds).flatten()
        geom_xpos[ids[:, None], geoms[None, :]] = xpos + quat.rotate(xquat, geom_pos)
        geom_xmat[ids[:, None], geoms[None, :]] = quat.to_matrix(quat.mul(xquat, geom_quat))

    def add_velocity(self, env_ids: torch.Tensor, delta_qvel: torch.Tensor) -> None:
        mask = self._as_mask(env_ids)
        n = int(mask.sum())
        if n == 0:
            return
        check(
            tuple(delta_qvel.shape) == (n, self.model.nv),
            f"add_velocity: delta_qvel must have shape ({n}, {self.model.nv}), got {tuple(delta_qvel.shape)}.",
        )
        check(bool(torch.isfinite(delta_qvel).all()), "add_velocity: delta_qvel must be finite.")
        # every substep begins with a full forward pass, so the new velocities act from the next step
        self.qvel[mask] += delta_qvel.to(self.device, torch.float32)

    # -- per-world parameters ---------------------------------------------------------------------

    def get_param(self, param: WorldParam) -> torch.Tensor:
        param = as_param(param)
        field = self._wp.to_torch(getattr(self._m, param.value))  # (1 or N, *field_shape)
        return field.expand(self.num_envs, *field.shape[1:]).to(torch.float64).clone()

    def set_param(
        self, param: WorldParam, values: torch.Tensor, *, env_ids: torch.Tensor, index: torch.Tensor | None = None
    ) -> None:
        param = as_param(param)
        mask = self._as_mask(env_ids)
        if not bool(mask.any()):
            return
        values = torch.as_tensor(values)
        check(bool(torch.isfinite(values).all()), f"set_param({param.name}): values must be finite.")
        self._expand(param.value)
        if param.needs_set_const:
            for name in _DERIVED_FROM_INERTIA:
                self._expand(name)
        field = self._wp.to_torch(getattr(self._m, param.value))  # (N, *field_shape), live
        ids = torch.nonzero(mask).flatten()
        values = values.to(self.device, field.dtype)
        if index is None:
            field[ids] = values
        else:
            idx = torch.as_tensor(index).to(self.device, torch.long)
            check(
                idx.ndim == 1 and bool(((idx >= 0) & (idx < field.shape[1])).all()),
                f"set_param({param.name}): index must be 1-D in [0, {field.shape[1]}).",
            )
            field[ids[:, None], idx[None, :]] = values
        if param.needs_set_const:
            self._set_const(mask)
        if param is WorldParam.BODY_POS:
            self._moved_static |= mask

    def _set_const(self, mask: torch.Tensor) -> None:
        """Recompute the derived constants of worlds ``mask``. MuJoCo Warp's ``set_const`` updates
        every world, and its float32 result differs from the float64 one ``put_model`` took from
        MuJoCo in the 6th digit, which is enough to change a sliding contact's outcome: the other
        worlds get their previous values back, so a write touches only the worlds it names."""
        derived = [self._wp.to_torch(getattr(self._m, n)) for n in _DERIVED_FROM_INERTIA if getattr(self._m, n).size]
        kept = [field[~mask].clone() for field in derived]
        with self._wp.ScopedDevice(self.wp_device):
            self._mjw.set_const(self._m, self._d)
        for field, rows in zip(derived, kept, strict=True):
            field[~mask] = rows

    def _expand(self, name: str) -> None:
        """Give model field ``name`` one row per world (a no-op when it has them already)."""
        wp = self._wp
        array = getattr(self._m, name, None)
        if array is None or array.shape[0] == self.num_envs or array.size == 0:
            return
        with wp.ScopedDevice(self.wp_device):
            tiled = wp.array(np.repeat(array.numpy(), self.num_envs, axis=0), dtype=array.dtype)
        tiled._is_batched = True
        setattr(self._m, name, tiled)
        self._graph = None  # the captured graph holds the old array's pointer

    def _as_mask(self, env_ids: torch.Tensor) -> torch.Tensor:
        ids = torch.as_tensor(env_ids).to(self.device)
        if ids.dtype == torch.bool:
            check(tuple(ids.shape) == (self.num_envs,), f"an env mask must have shape ({self.num_envs},).")
            return ids.clone()
        ids = ids.long().flatten()
        check(
            ids.numel() == 0 or (int(ids.min()) >= 0 and int(ids.max()) < self.num_envs),
            f"env ids must be in [0, {self.num_envs}), got {ids.tolist()[:8]}.",
        )
        mask = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        mask[ids] = True
        return mask

    @property
    def num_diverged(self) -> int:
        return self._num_diverged

    def close(self) -> None:
        self._graph = None
        self._d = None
        self._m = None


def _buffer_sizes(model: mujoco.MjModel, key: int, cfg: SimCfg, device: str) -> tuple[int, int]:
    """Per-world contact and constraint capacity: the configured ones, or ``_HEADROOM`` times what
    MuJoCo Warp itself finds for one world at the default state. (Its contact buffer also holds the
    narrowphase's candidates beyond the margin, which make no constraint: ~10x the C engine's
    ``ncon`` for the hand at its grasp, so the C count cannot size it.)"""
    if cfg.nconmax is not None and cfg.njmax is not None:
        return cfg.nconmax, cfg.njmax
    wp, mjw = import_warp()
    data = mujoco.MjData(model)
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    with wp.ScopedDevice(device):
        probe_model = put_model(model)
        probe = mjw.put_data(model, data, nworld=1, nconmax=_PROBE_NCONMAX, njmax=max(_PROBE_NJMAX, 4 * data.nefc))
        mjw.forward(probe_model, probe)
        found_contacts, found_rows = int(probe.nacon.numpy()[0]), int(probe.nefc.numpy()[0])
    nconmax = cfg.nconmax or max(64, _HEADROOM * found_contacts)
    njmax = cfg.njmax or max(128, _HEADROOM * found_rows)
    log.debug(
        "warp buffers: %d contacts, %d constraint rows per world (found %d, %d at the default state)",
        nconmax,
        njmax,
        found_contacts,
        found_rows,
    )
    return int(nconmax), int(njmax)


def _static_geoms(model: mujoco.MjModel) -> tuple[torch.Tensor, torch.Tensor]:
    """(geom ids, body ids) of geoms on bodies welded to the world, other than the world itself."""
    bodies = model.geom_bodyid
    static = (model.body_weldid[bodies] == 0) & (bodies != 0) & (model.body_mocapid[model.body_rootid[bodies]] == -1)
    geoms = np.flatnonzero(static)
    return torch.as_tensor(geoms, dtype=torch.long), torch.as_tensor(bodies[geoms], dtype=torch.long)


def _rows(field: torch.Tensor, worlds: torch.Tensor) -> torch.Tensor:
    """The rows of a (1 or N, ...) model field for the worlds ``worlds`` (mask)."""
    if field.shape[0] == 1:
        return field.expand(int(worlds.sum()), *field.shape[1:])
    return field[worlds]
