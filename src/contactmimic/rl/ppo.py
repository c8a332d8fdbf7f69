"""rsl_rl's PPO with one addition every method of the comparisons uses: an optionally shared
actor-critic history trunk.

``share_history_encoder=True`` makes the critic read the history through the *actor's* encoder
(the DragMesh-2 reference's ``separate: false``): the value loss then trains the encoder with the
policy loss, which gives a history encoder a dense learning signal from the first update. The link
is made before PPO builds its optimizer, so the shared parameters enter it once (through the actor).
"""

from __future__ import annotations

from rsl_rl.algorithms import PPO

from contactmimic.errors import ConfigError


class ContactPPO(PPO):
    def __init__(self, actor, critic, storage, share_history_encoder: bool = False, **kwargs) -> None:
        if share_history_encoder:
            if not hasattr(critic, "share_history_encoder"):
                raise ConfigError("share_history_encoder needs HistoryModel actor and critic.")
            critic.share_history_encoder(actor)
        super().__init__(actor, critic, storage, **kwargs)
