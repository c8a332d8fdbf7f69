"""DragMesh-2: a floating 51-DoF hand opens articulated objects whose joint is never actuated."""

from contactmimic.assets.articulated.objects import DEFAULT_OBJECTS, ObjectCfg, ObjectInfo, get_object, object_spec
from contactmimic.tasks.articulated.config import (
    articulated_env_cfg,
    articulated_mixed_cfg,
    build_articulated_scene,
    with_fixed_damping,
)

__all__ = [
    "DEFAULT_OBJECTS",
    "ObjectCfg",
    "ObjectInfo",
    "articulated_env_cfg",
    "articulated_mixed_cfg",
    "build_articulated_scene",
    "get_object",
    "object_spec",
    "with_fixed_damping",
]
