"""Join the per-object study (PICA, state-only and the three scripted baselines, three seeds) and the
five other learned methods' finished units into one results file and report: the study's whole
table per object in one place, with each method's coverage stated.

The two sweeps share the protocol (the reference's control, 64 worlds x 32 steps x 150 iterations,
best and last checkpoints and EMA at play, 20 episodes per damping and mode), so their rows are
joined as they are; the summary, the robustness table and the plots are recomputed over the joined
rows by the functions the sweeps use (``contactmimic.eval``). A method's seed enters only once its
units cover all seven objects (a seed part-way would weight its objects unequally); a method short of
seeds is averaged over the whole seeds it has: the report's row labels, its coverage table and
``coverage`` in the file (which counts every finished unit) say which.

    .venv/bin/python scripts/dragmesh_combined.py --out docs/results/dragmesh_per_object/all_methods
"""

from __future__ import annotations

import argparse
import gzip
import json
import shlex
import sys
from pathlib import Path

STUDY = Path("docs/results/dragmesh_per_object/results.json.gz")
UNITS_FOLDER = Path("docs/results/dragmesh_per_object/methods")


def combined(study: dict, units_folder: Path) -> dict:
    """The joined results dict (the study's schema, plus ``coverage``)."""
    from contactmimic.bench.dragmesh import merge_units, preset, unit_path
    from contactmimic.eval.articulated import results_header, summarize
    from contactmimic.eval.curve import summarize_curve

    cfg = preset("per_object_methods", out=str(units_folder))
    rows, curve_rows = merge_units(cfg, whole_seeds=True)  # a seed part-way would weight its objects unequally
    overlap = {r["method"] for r in rows} & {r["method"] for r in study["results"]}
    if overlap:
        raise SystemExit(f"dragmesh_combined.py: methods in both sources: {sorted(overlap)}")
    results = study["results"] + rows
    seeds: dict[str, set[int]] = {}
    for r in results:
        seeds.setdefault(r["method"], set()).update(int(k) for k in r["episodes_by_seed"])
    merged = results_header(
        episodes=study["episodes"],
        damping_levels=study["damping_levels"],
        modes=study["modes"],
        seeds={m: sorted(v) for m, v in seeds.items()},
        objects=study["objects"],
    )
    coverage = {}
    for method in cfg.methods:
        done = sum(unit_path(cfg, o, method, s).is_file() for o in cfg.objects for s in cfg.seeds)
        coverage[method] = {"done": done, "of": len(cfg.objects) * len(cfg.seeds)}
    for method in sorted({r["method"] for r in study["results"]}):
        if not method.endswith(("_last", "_ema")):  # the study is complete: every object, every seed it ran
            of = len(study["objects"]) * len(study["seeds"][method])
            coverage[method] = {"done": of, "of": of}
    curve = study["curve"]["rows"] + curve_rows
    return merged | {
        "results": results,
        "summary": summarize(results),
        "training": study["training"],
        "coverage": coverage,
        "curve": {"damping": 1.0, "mode": "deterministic", "rows": curve, "summary": summarize_curve(curve)},
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, default=STUDY, help="the per-object study's results.json.gz")
    parser.add_argument("--units", type=Path, default=UNITS_FOLDER, help="the methods' results folder (its units/)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    for path in (args.study, args.units / "units"):
        if not path.exists():
            print(f"dragmesh_combined.py: no such file or folder: {path}", file=sys.stderr)
            return 2
    from contactmimic.atomic import replacing
    from contactmimic.eval.report import write_report

    data = combined(json.loads(gzip.decompress(args.study.read_bytes())), args.units)
    args.out.mkdir(parents=True, exist_ok=True)
    results_path = args.out / "results.json.gz"
    with replacing(results_path) as tmp:
        Path(tmp).write_bytes(gzip.compress(json.dumps(data).encode(), compresslevel=9))
    command = "python scripts/dragmesh_combined.py " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    report = write_report(results_path, args.out / "report.md", command=command)
    print(json.dumps({"results": str(results_path), "report": str(report), "coverage": data["coverage"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
