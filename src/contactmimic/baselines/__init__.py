"""Controllers that need no learning, driving the articulated task through its own action space."""

from contactmimic.baselines.adaptive import AdaptiveOpener
from contactmimic.baselines.parallel_jaw import ParallelJaw
from contactmimic.baselines.tracking import TrajectoryTracking

__all__ = ["AdaptiveOpener", "ParallelJaw", "TrajectoryTracking"]
