"""Does a later G1 recipe hold on a motion? The two rules of docs/results/contactmimic_ten/README.md ("The recipe
from 2026-12-25"), read from committed files only, so the verdicts can be checked without rerunning anything.

- **Reading** (the recipe against the motion's 64-world study, seed 0 against seed 0, last checkpoints, the
  kicked-start protocol): it holds when the recipe's terminations (mean of command on and off) are at least
  ``DROP`` below the study's, or stay at or under the issue's bar ``BAR`` where the study's already were (the
  amendment of 07:14 UTC), and its root-relative MPJPE (mean of on and off) is at most ``MM`` above the study's.
  From ``contact_<motion>/results.json`` and ``contact_<motion>/<recipe>/results.json``.
- **Replacement** (the rule's chosen checkpoint against the shipped policy): it replaces the shipped one when its
  kicked terminations are at least ``DROP`` lower and its still-start root-relative MPJPE at most ``MM`` higher.
  From ``contact_<motion>/<recipe>/chosen.json`` (``scripts/choose_checkpoint.py``'s line, its candidates cached
  in ``checkpoints_eval/``) and the shipped record ``src/contactmimic/policies/<motion>.json``; once the chosen one
  has been shipped, against the record it replaced (kept in ``contact_<motion>/policies/``), so the verdict reads
  the same after the replacement as before it. Where the shipped one's kicked terminations are already at or under
  ``BAR`` (the floor, amended 08:56 UTC), the verdict is the fresh test's: ``<recipe>/replacement_test/<chosen>.json``
  against ``replacement_test/shipped_*.json`` (``scripts/where_it_falls.py``, 64 kicked episodes each): at most as
  many falls as the shipped one and at most ``FLOOR_FALLS``, at most ``MM`` above its still-start error.
  From the fifth motion on, the verdict is ``chosen.json``'s own (``choose_checkpoint.py --against``: both
  policies on the same 64-episode protocol, the switch first), read as it is.

Prints one JSON line per motion; ``--markdown`` prints the table the ten-motion README shows instead.

    .venv/bin/python scripts/recipe_reading.py sit_and_squat sit_in_front_of_table --markdown
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from contactmimic.errors import ConfigError

DROP = 0.10
BAR = 0.10
MM = 10.0
FLOOR_FALLS = 6
"""The most falls in the floor's fresh test of 64 kicked episodes (0.094, under the bar)."""
CONDITIONS = ("original-on", "original-off")
ROOT = Path(__file__).resolve().parents[1]


def _shipped_from(shipped_path: Path, recipe: str) -> bool:
    """Whether the package's policy of this motion now comes from the recipe's run (its record's source checkpoint)."""
    if not shipped_path.is_file():
        return False
    return f"_{recipe}/" in json.loads(shipped_path.read_text()).get("source_checkpoint", "")


def seed0(results: dict, metric: str, method: str = "contactmimic") -> float:
    """Seed 0's mean of ``metric`` over its episodes, averaged over command on and off."""
    policies = results["methods"][method]
    index = next((i for i, p in enumerate(policies) if "_s0_" in Path(p).name), None)
    if index is None:
        raise ConfigError(f"no seed-0 policy of {method} among {policies}")
    values = []
    for row in results["results"]:
        if row["method"] == method and row["condition"] in CONDITIONS:
            # an episode that ends before the clip's first contact has no pair share (NaN): left out, as the report does
            episodes = [e[metric] for e in row["episodes_by_seed"][index] if e.get(metric) is not None
                        and not math.isnan(e[metric])]
            values.append(sum(episodes) / len(episodes) if episodes else float("nan"))
    return sum(values) / len(values)


def figures(results: dict) -> dict:
    return {m: round(seed0(results, m), 3) for m in ("terminated", "mpjpe_root_mm", "contact_steps_motion")}


def _mean(start: dict, metric: str) -> float:
    return sum(start[c][metric] for c in CONDITIONS) / len(CONDITIONS)


def reading(motion: str, recipe: str, results_root: Path, policies_root: Path) -> dict:
    base_path = results_root / f"contact_{motion}" / "results.json"
    new_path = results_root / f"contact_{motion}" / recipe / "results.json"
    for path in (base_path, new_path):
        if not path.is_file():
            raise ConfigError(f"{motion}: {path} does not exist (train and evaluate the motion first)")
    base, new = (figures(json.loads(p.read_text())) for p in (base_path, new_path))
    drop_needed = base["terminated"] > BAR
    holds_falls = (new["terminated"] <= base["terminated"] - DROP) if drop_needed else new["terminated"] <= BAR
    out = {"motion": motion, "recipe": recipe, "study_64_worlds_s0": base, "recipe_s0": new,
           "reading": {"falls": holds_falls, "mpjpe": new["mpjpe_root_mm"] <= base["mpjpe_root_mm"] + MM,
                       "rule": (f"terminated {DROP:.2f} lower" if drop_needed else f"terminated <= {BAR:.2f}")
                               + f", MPJPE <= +{MM:.0f} mm"}}
    out["reading"]["holds"] = out["reading"]["falls"] and out["reading"]["mpjpe"]
    chosen_path = results_root / f"contact_{motion}" / recipe / "chosen.json"
    shipped_path = policies_root / f"{motion}.json"
    if chosen_path.is_file() and chosen_path.stat().st_size:
        line = json.loads(chosen_path.read_text().strip().splitlines()[-1])
        if "replacement" in line:  # the rule from the fifth motion on: choose_checkpoint's own verdict
            rep = line["replacement"]
            out["replacement"] = {"chosen": line["chosen"], "chosen_figures": rep["chosen"],
                                  "shipped_figures": rep["shipped"], "shipped_source": rep["shipped_policy"],
                                  "switches": {"chosen": rep["chosen"]["switches"],
                                               "shipped": rep["shipped"]["switches"]},
                                  "already_shipped": _shipped_from(shipped_path, recipe), "replaces": rep["replaces"],
                                  "rule": "from the fifth motion on (64 episodes, both on the same protocol)"}
            return out
    if chosen_path.is_file() and chosen_path.stat().st_size and shipped_path.is_file():
        chosen = json.loads(chosen_path.read_text().strip().splitlines()[-1])["chosen"]
        cached = results_root / f"contact_{motion}" / recipe / "checkpoints_eval"
        start = {s: {r["condition"]: {m: r["metrics"][m]["mean"] for m in ("terminated", "mpjpe_root_mm")}
                     for r in json.loads((cached / f"curve_{chosen}{'' if s == 'kicked' else '_still'}.json")
                                         .read_text())["results"]} for s in ("kicked", "still")}
        shipped_record = json.loads(shipped_path.read_text())
        this_run = f"_{recipe}/"
        shipped_from_this_run = this_run in shipped_record["source_checkpoint"]
        if shipped_from_this_run:  # already replaced: read the verdict against the record it replaced
            kept_dir = results_root / f"contact_{motion}" / "policies"
            kept = [json.loads(p.read_text()) for p in sorted(kept_dir.glob("*.json"))]
            kept = [r for r in kept if r.get("name") == motion and this_run not in r.get("source_checkpoint", "")]
            if len(kept) != 1:
                raise ConfigError(f"{motion}: shipped from {recipe}, but {len(kept)} replaced records in "
                                  f"contact_{motion}/policies/ (expected one)")
            shipped_record = kept[0]
        shipped = shipped_record["results"]
        mine = {"kicked_terminated": _mean(start["kicked"], "terminated"),
                "still_mpjpe_root_mm": _mean(start["still"], "mpjpe_root_mm")}
        theirs = {"kicked_terminated": _mean(shipped["kicked"], "terminated"),
                  "still_mpjpe_root_mm": _mean(shipped["still"], "mpjpe_root_mm")}
        mpjpe_ok = mine["still_mpjpe_root_mm"] <= theirs["still_mpjpe_root_mm"] + MM
        out["replacement"] = {
            "chosen": chosen, "chosen_figures": {k: round(v, 3) for k, v in mine.items()},
            "shipped_figures": {k: round(v, 3) for k, v in theirs.items()},
            "shipped_source": shipped_record["source_checkpoint"], "already_shipped": shipped_from_this_run,
            "as_written": mine["kicked_terminated"] <= theirs["kicked_terminated"] - DROP and mpjpe_ok,
        }
        out["replacement"]["replaces"] = out["replacement"]["as_written"]
        if theirs["kicked_terminated"] <= BAR:
            out["replacement"] |= floor_test(results_root / f"contact_{motion}" / recipe / "replacement_test", chosen,
                                             mpjpe_ok)
    return out


def floor_test(folder: Path, chosen: str, mpjpe_ok: bool) -> dict:
    """The floor's verdict from the fresh 64-episode falls of the candidate and the shipped policy (None when the
    test has not been run)."""
    mine, shipped = folder / f"{chosen}.json", sorted(folder.glob("shipped_*.json"))
    if not mine.is_file() or len(shipped) != 1:
        return {"floor_test": None, "replaces": None}
    falls = {name: sum(e["fell"] for e in json.loads(p.read_text())["episodes"])
             for name, p in (("chosen", mine), ("shipped", shipped[0]))}
    return {"floor_test": falls,
            "replaces": falls["chosen"] <= falls["shipped"] and falls["chosen"] <= FLOOR_FALLS and mpjpe_ok}


def markdown(rows: list[dict]) -> str:
    lines = ["| motion | 64 worlds, seed 0: terminated, root-rel. MPJPE (mm), pairs | the recipe, seed 0 | reading | "
             "chosen vs shipped: kicked terminated, still MPJPE (mm) | replaces |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        b, n = r["study_64_worlds_s0"], r["recipe_s0"]
        rep = r.get("replacement")
        rep_s = "-"
        if rep:
            mine, theirs = rep["chosen_figures"], rep["shipped_figures"]
            rep_s = (f"{rep['chosen']}: {mine['kicked_terminated']:.2f}, {mine['still_mpjpe_root_mm']:.0f} vs "
                     f"{theirs['kicked_terminated']:.2f}, {theirs['still_mpjpe_root_mm']:.0f}")
            if "switches" in rep:
                rep_s += (f"; switches: {'yes' if rep['switches']['chosen'] else 'no'} vs "
                          f"{'yes' if rep['switches']['shipped'] else 'no'} (64 episodes)")
            if "floor_test" in rep:
                test = rep["floor_test"]
                rep_s += (f"; the floor's test: {test['chosen']} against {test['shipped']} falls of 64 (at most "
                          f"{FLOOR_FALLS})" if test else "; the floor's test not yet run")
        lines.append(
            f"| {r['motion'].replace('_', ' ')} | {b['terminated']:.2f}, {b['mpjpe_root_mm']:.0f}, "
            f"{b['contact_steps_motion']:.2f} | {n['terminated']:.2f}, {n['mpjpe_root_mm']:.0f}, "
            f"{n['contact_steps_motion']:.2f} | {'holds' if r['reading']['holds'] else '**does not hold**'} "
            f"({r['reading']['rule']}) | {rep_s} | {_verdict(rep)} |")
    return "\n".join(lines) + "\n"


def _verdict(rep: dict | None) -> str:
    if not rep:
        return "-"
    if rep["replaces"] is None:
        return "pending"
    return ("yes" if rep["replaces"] else "no") + (" (shipped)" if rep["already_shipped"] else "")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("motions", nargs="+")
    parser.add_argument("--recipe", default="envs256_sym")
    parser.add_argument("--results", type=Path, default=ROOT / "docs/results")
    parser.add_argument("--policies", type=Path, default=ROOT / "src/contactmimic/policies")
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()
    try:
        rows = [reading(m, args.recipe, args.results, args.policies) for m in args.motions]
    except ConfigError as exc:
        parser.exit(2, f"recipe_reading: {exc}\n")
    if args.markdown:
        print(markdown(rows), end="")
    else:
        for row in rows:
            print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
