"""The names of the sensors that ``sim.spec`` (and the scenes built with it) add: ``<kind>:<object>``.

Why one home: terms, metrics, the sim-to-sim runner and the scenes all look sensors up by name, and
a name spelled by hand in thirty places drifts; these functions are the only spelling.
"""

from __future__ import annotations


def framepos(obj: str) -> str:
    """World position (3) of a body or site."""
    return f"framepos:{obj}"


def framequat(obj: str) -> str:
    """World orientation (4, wxyz) of a body or site."""
    return f"framequat:{obj}"


def framelinvel(obj: str) -> str:
    """World linear velocity (3) of a body or site."""
    return f"framelinvel:{obj}"


def frameangvel(obj: str) -> str:
    """World angular velocity (3) of a body or site."""
    return f"frameangvel:{obj}"


def jointpos(joint: str) -> str:
    """Position (1) of a hinge or slide joint."""
    return f"jointpos:{joint}"


def jointvel(joint: str) -> str:
    """Velocity (1) of a hinge or slide joint."""
    return f"jointvel:{joint}"


def actuatorfrc(actuator: str) -> str:
    """The force (1) an actuator applied, in joint space."""
    return f"actuatorfrc:{actuator}"
