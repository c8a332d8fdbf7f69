"""The ``contactmimic`` command: a table of handlers over the project's configs (``table.py``).

    contactmimic list                         task ids, one per line, then the description
    contactmimic train TASK [--method pica] [--iterations 150] [--num-envs 64] [--resume RUN_DIR]
    contactmimic eval --checkpoint PATH [--episodes 20] [--stochastic]
    contactmimic export CHECKPOINT --onnx [--out FILE.onnx]
    contactmimic play POLICY [--viewer auto|web|native] [--port 8080] [--object NAME] [--out FILE.mp4]
    contactmimic policies [--json]            the shipped policies, a table (POLICY may be one's name)
    contactmimic eval-contact --method NAME=CKPT[,CKPT] ... [--episodes 16] [--out DIR]
    contactmimic bench sim|train|dragmesh|contactmimic|ten|dataset|act ...
    contactmimic render OBJECT --out FILE.mp4 [--still FILE.png]
    contactmimic object import PATH --joint NAME --handle NAME --out DIR
    contactmimic demo export --out DIR [--objects NAME ...]
    contactmimic motion import|author|view ...
    contactmimic deploy POLICY [--clip CLIP.npz | --motion NAME] [--switch 100:pelvis=off]
    contactmimic sim2sim POLICY [--motion NAME] [--runs 10] [--latency-ms 1] [--out FILE.json]
    contactmimic dataset synth|validate|view ...

Each command's flags are the fields of its dataclass (``contactmimic COMMAND --help``). Errors in
what the user gave (a bad value, a missing, empty, truncated or foreign file) print one line,
``contactmimic: error: ...`` naming the file and what is wrong, write nothing, and exit 2 (3 where
offscreen rendering is unavailable, 130 on Ctrl-C); ``--debug`` adds the traceback.
"""

from __future__ import annotations

import logging
import os
import sys
import traceback

import tyro

from contactmimic.errors import ConfigError


def _refuse_repeated_flags(words: tuple[str, ...], rest: list[str]) -> None:
    """tyro keeps only the last of a repeated flag: ``--method a=x --method b=y`` would evaluate b alone,
    silently. A repeat is refused in one line that says how to give several values."""
    flags = [a.split("=", 1)[0] for a in rest if a.startswith("--") and len(a) > 2]
    repeated = sorted({f for f in flags if flags.count(f) > 1})
    if repeated:
        raise ConfigError(
            f"{' '.join(words)}: {repeated[0]} is given more than once (only the last would count); "
            f"give all its values after one flag: {repeated[0]} VALUE VALUE ..."
        )


def _parse(table: dict, argv: list[str]):
    """Pick the subcommand by its leading words, then let tyro parse the rest into its dataclass."""
    for words, command in table.items():
        if tuple(argv[: len(words)]) == words:
            rest = argv[len(words) :]
            _refuse_repeated_flags(words, rest)
            default = command.default(rest) if command.default is not None else None
            return command, tyro.cli(command.cfg, args=rest, prog="contactmimic " + " ".join(words), default=default)
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        raise SystemExit(0)
    shown = ", ".join(" ".join(w) for w in table)
    got = " ".join(argv[:2]) if argv else "(nothing)"
    print(f"contactmimic: error: unknown command {got!r}. Commands: {shown}.", file=sys.stderr)
    raise SystemExit(2)


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit code."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    # MuJoCo picks its GL backend when first imported; headless machines render through EGL. Set
    # before the command table imports anything that imports MuJoCo.
    os.environ.setdefault("MUJOCO_GL", "egl")
    from contactmimic.cli.table import COMMANDS, Context
    from contactmimic.video import RenderUnavailableError

    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    try:
        command, cfg = _parse(COMMANDS, argv)
        return command.handler(cfg, Context(argv=tuple(argv)))
    except ConfigError as err:
        if debug:
            traceback.print_exc()
        print(f"contactmimic: error: {err}", file=sys.stderr)
        return 2
    except RenderUnavailableError as err:
        print(f"contactmimic: error: {err}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(
            "contactmimic: interrupted; what was finished is kept, and the same command continues from it.",
            file=sys.stderr,
        )
        return 130
