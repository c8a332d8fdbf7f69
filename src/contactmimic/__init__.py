"""contactmimic: contact-aware imitation learning in MuJoCo.

Layers, each importing only what stands below it (see DESIGN.md): ``sim`` and ``motion`` at the
bottom, ``contact`` and ``envs`` above them, then ``tasks``, ``registry``, ``rl``, ``eval``,
``tactile`` and ``cli`` at the top. Importing the package has no side effects.
"""

__version__ = "0.1.0"
