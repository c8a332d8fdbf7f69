"""Contact as data: logical contact bodies and object parts, their sensors, label maps, metrics.

Knows nothing of tasks: a task hands a ``ContactSpec`` to ``add_contact_sensors`` when it builds its
scene, and the env decodes the compiled sensors with ``ContactSensor`` every step.
"""

from contactmimic.contact.metrics import ContactScores, contact_impulse, num_bodies_in_contact, score_contacts
from contactmimic.contact.sensor import ContactSensor, ContactState
from contactmimic.contact.spec import ContactSpec, add_contact_sensors

__all__ = [
    "ContactScores",
    "ContactSensor",
    "ContactSpec",
    "ContactState",
    "add_contact_sensors",
    "contact_impulse",
    "num_bodies_in_contact",
    "score_contacts",
]
