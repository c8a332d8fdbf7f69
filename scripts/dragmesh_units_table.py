"""Print the per-object methods' x4 table from finished units (``bench dragmesh --preset
per_object_methods`` writes one ``units/<object>/<method>_s<seed>.json.gz`` per training).

Each cell is deterministic demo-definition success at damping x4 over 20 episodes, at the best
checkpoint / the last / the best with EMA actions, with the share of episodes that lost the handle
at the best checkpoint in brackets; a dash is a unit not yet trained. With ``--results`` (the
per-object study's ``results.json.gz``) PICA's and state-only's same seed stand beside them, at the
best checkpoint.

With ``--summary`` it prints instead one row per method for the seed averaged over the seven
objects (objects weighted equally, 140 episodes), best first: demo-definition success at x4 at
the best checkpoint with its 95 % episode-bootstrap CI (``contactmimic.eval.stats``, as the
study's summary computes it), at the last checkpoint and with EMA actions, the share that lost the
handle and the range-reading success. Only methods whose seed covers every object are printed, so
no mean is over fewer objects than its neighbours'.

    .venv/bin/python scripts/dragmesh_units_table.py docs/results/dragmesh_per_object/methods/units --seed 0 \
        --results docs/results/dragmesh_per_object/results.json.gz
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from pathlib import Path

METHODS = ("flat_history", "gru", "transformer", "gla_no_pica", "pica_no_gla")
OBJECTS = ("drawer_wide", "drawer_tall", "door_left", "door_right", "door_wide", "dishwasher", "microwave")


def x4_cell(unit: dict, method: str) -> str:
    """'best / last / EMA (detached)' for one unit at damping 4, deterministic."""
    rows = {r["method"]: r["metrics"] for r in unit["results"] if r["mode"] == "deterministic" and r["damping"] == 4.0}
    best, last, ema = (rows[f"{method}{suffix}"]["success_demo"]["mean"] for suffix in ("", "_last", "_ema"))
    return f"{best:.2f} / {last:.2f} / {ema:.2f} ({rows[method]['detached']['mean']:.2f})"


def study_cell(results: dict, method: str, obj: str, seed: int) -> str:
    """'success (detached)' of one seed of the per-object study's ``method`` at x4, best checkpoint."""
    for r in results["results"]:
        if (r["method"], r["object"], r["damping"], r["mode"]) == (method, obj, 4.0, "deterministic"):
            episodes = r["episodes_by_seed"][str(seed)]
            success = sum(e["success_demo"] for e in episodes) / len(episodes)
            return f"{success:.2f} ({sum(e['detached'] for e in episodes) / len(episodes):.2f})"
    return "-"


def _x4_episodes(rows: list[dict], method: str, seed: int) -> list[dict]:
    """One seed's deterministic x4 episodes of ``method`` over the objects, in OBJECTS order ([] if
    an object is missing)."""
    by_object = {
        r["object"]: r["episodes_by_seed"].get(str(seed), [])
        for r in rows
        if (r["method"], r["damping"], r["mode"]) == (method, 4.0, "deterministic")
    }
    if any(not by_object.get(obj) for obj in OBJECTS):
        return []
    return [e for obj in OBJECTS for e in by_object[obj]]


def _share(episodes: list[dict], key: str) -> float:
    return sum(e[key] for e in episodes) / len(episodes)


def summary_table(units_dir: Path, seed: int, results: dict | None = None) -> str:
    """The seed's x4 row per method over the seven objects (see the module docstring)."""
    from contactmimic.eval.stats import bootstrap_mean

    unit_rows = []
    for obj in OBJECTS:
        for method in METHODS:
            path = units_dir / obj / f"{method}_s{seed}.json.gz"
            if path.is_file():
                unit_rows += json.loads(gzip.decompress(path.read_bytes()))["results"]
    candidates = [(m, unit_rows) for m in METHODS]
    if results:
        candidates += [(m, results["results"]) for m in ("pica", "state_only")]
    lines = [
        "| method | best x4 [95 % CI] | last x4 | EMA x4 | detached x4 (best) | success (range) x4 (best) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    ranked = []
    for method, rows in candidates:
        episodes = {suffix: _x4_episodes(rows, method + suffix, seed) for suffix in ("", "_last", "_ema")}
        if all(episodes.values()):
            ranked.append((bootstrap_mean([[float(e["success_demo"]) for e in episodes[""]]]), method, episodes))
    for est, method, episodes in sorted(ranked, key=lambda t: -t[0].mean):
        best = episodes[""]
        cells = [
            f"{est.mean:.2f} [{est.low:.2f}, {est.high:.2f}]",
            f"{_share(episodes['_last'], 'success_demo'):.2f}",
            f"{_share(episodes['_ema'], 'success_demo'):.2f}",
            f"{_share(best, 'detached'):.2f}",
            f"{_share(best, 'success_range'):.2f}",
        ]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table(units_dir: Path, seed: int, results: dict | None = None) -> str:
    study = ("pica", "state_only") if results else ()
    lines = ["| object | " + " | ".join(METHODS + study) + " |", "|---|" + "---:|" * (len(METHODS) + len(study))]
    for obj in OBJECTS:
        cells = []
        for method in METHODS:
            path = units_dir / obj / f"{method}_s{seed}.json.gz"
            cells.append(x4_cell(json.loads(gzip.decompress(path.read_bytes())), method) if path.is_file() else "-")
        cells += [study_cell(results, m, obj, seed) for m in study]
        lines.append(f"| {obj} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("units", type=Path)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--results", type=Path, help="the per-object study's results.json.gz")
    parser.add_argument("--summary", action="store_true", help="one row per method over the seven objects")
    args = parser.parse_args()
    for path in (args.units, args.results):
        if path is not None and not path.exists():
            print(f"dragmesh_units_table.py: no such file or folder: {path}", file=sys.stderr)
            return 2
    results = json.loads(gzip.decompress(args.results.read_bytes())) if args.results else None
    print((summary_table if args.summary else table)(args.units, args.seed, results))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # the reader stopped early (``| head``): not an error of the table
        sys.stdout = None
        sys.exit(0)
