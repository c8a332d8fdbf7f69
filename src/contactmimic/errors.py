"""Error helpers shared by every layer: bad input gets a message that names the problem and the
valid choices, never a traceback from deep inside."""

from __future__ import annotations

import contextlib
import difflib
from collections.abc import Iterable, Iterator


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
    plural = kind[:-1] + "ies" if kind.endswith("dy") else kind + "s"
    return ConfigError(f"Unknown {kind} {name!r}.{hint} Valid {plural}: {shown}.")


def check(condition: bool, message: str) -> None:
    """Raise ``ConfigError(message)`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(message)


@contextlib.contextmanager
def reading(path, what: str) -> Iterator[None]:
    """Turn any failure while reading the user's file ``path`` into one ``ConfigError`` naming the
    file and what it should have been: a truncated zip, random bytes, a broken JSON or protobuf
    otherwise surface as numpy's, json's or onnx's own exception types deep inside a reader.
    A ``ConfigError`` raised inside gets the file's name in front unless it names it already;
    interrupts are never caught."""
    try:
        yield
    except ConfigError as err:
        if str(getattr(path, "name", path)) in str(err):
            raise
        raise ConfigError(f"{path}: {err}") from err
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as err:  # whatever the parser raised: the user's file is not what it should be
        detail = str(err).strip().splitlines()[0][:200] if str(err).strip() else type(err).__name__
        raise ConfigError(f"{path} is not a readable {what} ({type(err).__name__}: {detail}).") from err
