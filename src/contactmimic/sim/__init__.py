"""Batched physics backends behind one interface (see ``backend.PhysicsBackend``)."""

from contactmimic.sim.backend import PhysicsBackend, SimCfg, WorldParam
from contactmimic.sim.cpu import CpuBackend

__all__ = ["CpuBackend", "PhysicsBackend", "SimCfg", "WorldParam", "make_backend"]


def make_backend(model, cfg: SimCfg) -> PhysicsBackend:
    """The backend ``cfg.backend`` names, over ``model``."""
    from contactmimic.errors import unknown_name

    if cfg.backend == "cpu":
        return CpuBackend(model, cfg)
    raise unknown_name("backend", cfg.backend, ["cpu"])
