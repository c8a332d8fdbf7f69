"""Visual-tactile-action data: the taxel layout of the hands and its sparse view (``layout``)."""
