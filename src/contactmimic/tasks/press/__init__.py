"""The built-in test task: a planar 2-link arm that presses a pad on a block when commanded.

Small enough to simulate thousands of steps per second on one core, it exercises every part of the
foundation: PD position actuators, frame/joint/actuator sensors, one logical contact body (the
fingertip) against two object parts (the ``pad`` it should press and the ``base`` it must not
touch), binary contact commands, per-world joint damping, resets and time-outs.
"""

from contactmimic.tasks.press.config import press_env_cfg
from contactmimic.tasks.press.scene import PRESS_CONTACT, build_press_scene

__all__ = ["PRESS_CONTACT", "build_press_scene", "press_env_cfg"]
