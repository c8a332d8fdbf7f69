"""Articulated objects for the hand task: procedural GAPartNet-like instances (``objects``), where
an object comes from (``library``), the settle check (``settle``), and the importers: ``normalize``
(the one normalization every import ends in), ``mjcf`` and ``urdf`` (the two sources) and
``importer`` (the dispatcher)."""
