"""Turning term configs into callables: classes are constructed once, functions bound to params."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from contactmimic.envs.config import TermCfg
from contactmimic.errors import ConfigError


def build_term(env: Any, name: str, cfg: TermCfg) -> Callable[..., Any]:
    """A callable ``term(env, *args)`` for ``cfg``; bad params fail here with the term's name."""
    params = dict(cfg.params)
    if inspect.isclass(cfg.func):
        try:
            return cfg.func(env, **params)
        except TypeError as err:
            raise ConfigError(f"Term {name!r} ({cfg.func.__name__}): {err}") from err
    signature = inspect.signature(cfg.func)
    accepted = list(signature.parameters)[1:]
    has_var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in signature.parameters.values())
    unknown = [k for k in params if k not in accepted]
    if unknown and not has_var_kw:
        raise ConfigError(f"Term {name!r} ({cfg.func.__name__}) got unknown params {unknown}; it accepts {accepted}.")
    func = cfg.func

    def bound(env_: Any, *args: Any) -> Any:
        return func(env_, *args, **params)

    return bound
