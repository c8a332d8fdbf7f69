"""Error helpers shared by every layer: bad input gets a message that names the problem and the
valid choices, never a traceback from deep inside."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class ConfigError(Exception):
    """A configuration value or a name is not valid; the message says what is allowed.

    Not a ``ValueError`` on purpose: tyro turns a ``ValueError`` raised while it builds a config
    into its own boxed message; a ``ConfigError`` passes through, so the CLI prints it as one line."""


def unknown_name(kind: str, name: str, valid: Iterable[str]) -> ConfigError:
    """A ``ConfigError`` for ``name`` not being one of ``valid``, with close matches first."""
    valid = sorted(valid)
    close = difflib.get_close_matches(name, valid, n=3)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    shown = ", ".join(valid) if valid else "(none)"
    return ConfigError(f"Unknown {kind} {name!r}.{hint} Valid {kind}s: {shown}.")


def check(condition: bool, message: str) -> None:
    """Raise ``ConfigError(message)`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(message)
