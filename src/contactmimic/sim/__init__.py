"""Batched physics backends behind one interface (see ``backend.PhysicsBackend``)."""

from contactmimic.sim.backend import BACKENDS, PhysicsBackend, SimCfg, WorldParam
from contactmimic.sim.cpu import CpuBackend

__all__ = ["BACKENDS", "CpuBackend", "PhysicsBackend", "SimCfg", "WorldParam", "make_backend"]


def make_backend(model, cfg: SimCfg) -> PhysicsBackend:
    """The backend ``cfg.backend`` names, over ``model``. The Warp backend is imported only when
    asked for (it needs the ``[gpu]`` extra)."""
    from contactmimic.errors import unknown_name

    if cfg.backend == "cpu":
        return CpuBackend(model, cfg)
    if cfg.backend == "warp":
        from contactmimic.sim.warp import WarpBackend

        return WarpBackend(model, cfg)
    raise unknown_name("backend", cfg.backend, BACKENDS)
