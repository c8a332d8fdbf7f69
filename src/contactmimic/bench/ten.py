"""The ten-motion study's summary: one row per library motion from its ``contact_<motion>/results.json``
(the ``bench contactmimic`` sweep's file), beside the study's finding for that motion.

A row says whether the motion meets the issue's bar: CONTACTMimic's commanded pair in contact more
with the command on than off with the 95 % CIs apart, terminations <= 0.10 in both settings, and its
MPJPE within 10 % of keypoint-only's (when that baseline was trained, and when both complete at least half
their episodes: ``MPJPE_COMPARABLE``); the no-augmentation ablation's
on / off beside it, and the free prop's displacement and lift where the motion has one. A motion without a
results file is listed as not run, so the table always has ten rows and says what is missing.

A later recipe's runs sit in a subfolder of each motion's (``contact_<motion>/<recipe>/results.json``, e.g.
``envs256_sym``); ``recipe`` reads those instead, so each recipe has its own table and neither overwrites the
other's figures.
"""

from __future__ import annotations

import json
from pathlib import Path

from contactmimic.errors import ConfigError, reading

_REAL = "the augmentation matters; on the real G1 0.8-1.0 success in each command setting"
STUDY_FINDINGS = {
    "wipe_whiteboard": _REAL,
    "sit_in_front_of_table": _REAL,
    "lean_on_backrest_1": _REAL,
    "lean_on_backrest_2": _REAL,
    "step_foot_on_chair": "the augmentation hardly matters",
    "sit_on_table": "the augmentation matters",
    "lean_against_table": "the augmentation matters",
    "sit_and_squat": (
        "the ablation's clearest failure (the same contact with the command on or off); "
        "on the real G1 0.8-1.0 success in each command setting"
    ),
    "kick_chair": "the augmentation hardly matters",
    "pick_up_box": "the augmentation matters; the box's displacement is measured",
}
"""What the study reports per motion, in one line, for the summary's last column: where the augmentation
matters (all but step foot on chair and kick chair), and the five motions run on the real robot."""
TERMINATED_BAR = 0.10
MPJPE_MARGIN = 0.10
MPJPE_COMPARABLE = 0.5
"""The most episodes (share, command on) a method may end early for its MPJPE to be compared: the error is
averaged over the steps an episode lived, so a policy that falls at once scores the clip's first second (a
collapsed seed of sit and squat: 74 mm, every episode fallen) and would pass the bar by falling. Past it the
check reads "n/c" (not comparable)."""


def _metric(results: dict, method: str, condition: str, name: str) -> dict | None:
    for r in results["results"]:
        if r["method"] == method and r["condition"] == condition:
            return r["metrics"].get(name)
    return None


def summary_row(motion: str, results: dict | None) -> dict:
    """The summary's figures for one motion (``results``: its results.json, or None when not run)."""
    row: dict = {"motion": motion, "study": STUDY_FINDINGS.get(motion, "")}
    if results is None:
        return row | {"run": False}
    sweep = results.get("sweep", {})
    row |= {
        "run": True,
        "seeds": len(sweep.get("seeds", [])),
        "seeds_by_method": {m: len(p) for m, p in (results.get("methods") or {}).items()},
        "env_steps": sweep.get("iterations", 0) * sweep.get("num_envs", 0) * sweep.get("num_steps_per_env", 0),
        "deployable": bool(sweep.get("deployable", False)),
    }
    for method in ("contactmimic", "keypoint", "noaug"):
        if not any(r["method"] == method and r["condition"] == "original-on" for r in results["results"]):
            continue
        # None: no episode reached a frame where the clip makes a contact (all ended before it)
        on = _metric(results, method, "original-on", "contact_steps_motion")
        off = _metric(results, method, "original-off", "contact_steps_motion")
        term = [_metric(results, method, c, "terminated") for c in ("original-on", "original-off")]
        mpjpe = _metric(results, method, "original-on", "mpjpe_root_mm")
        disp = [_metric(results, method, c, "object_displacement") for c in ("original-on", "original-off")]
        lift = [_metric(results, method, c, "object_lift") for c in ("original-on", "original-off")]
        row[method] = {
            "on": on,
            "off": off,
            "terminated": [t["mean"] for t in term if t],
            "mpjpe_root_mm": mpjpe["mean"] if mpjpe else None,
            "displacement": [d["mean"] if d else None for d in disp],
            "lift": [d["mean"] if d else None for d in lift],
            "apart": bool(on and off and on["ci95"][0] > off["ci95"][1]),
        }
    cm, kp = row.get("contactmimic"), row.get("keypoint")
    if cm:
        row["meets"] = {
            "apart": cm["apart"],
            "terminated": bool(cm["terminated"]) and max(cm["terminated"]) <= TERMINATED_BAR,
            "mpjpe": _mpjpe_check(cm, kp),
        }
    return row


def _mpjpe_check(cm: dict, kp: dict | None) -> bool | str | None:
    """CONTACTMimic's error within ``MPJPE_MARGIN`` of keypoint-only's: None without both errors, "n/c"
    when either ends more than ``MPJPE_COMPARABLE`` of its episodes early with the command on."""
    if not kp or kp["mpjpe_root_mm"] is None or cm["mpjpe_root_mm"] is None:
        return None
    if max(cm["terminated"][:1] + kp["terminated"][:1]) > MPJPE_COMPARABLE:
        return "n/c"
    return cm["mpjpe_root_mm"] <= (1 + MPJPE_MARGIN) * kp["mpjpe_root_mm"]


def _share(m: dict | None) -> str:
    if not m:
        return "-"
    lo, hi = m["ci95"]
    return f"{m['mean']:.2f} [{lo:.2f}, {hi:.2f}]"


def _yes(flag: bool | str | None) -> str:
    if isinstance(flag, str):  # a check that cannot be read ("n/c")
        return flag
    return "-" if flag is None else ("yes" if flag else "**no**")


def _seeds(row: dict) -> str:
    """CONTACTMimic's seed count, with the baselines' where they differ (a study grown unevenly)."""
    counts = row.get("seeds_by_method") or {}
    cm = counts.get("contactmimic", row["seeds"])
    others = [f"{m} {n}" for m, n in counts.items() if m != "contactmimic" and n != cm]
    return f"{cm} ({', '.join(others)})" if others else str(cm)


def summary_markdown(rows: list[dict]) -> str:
    """The summary table: one line per motion, the bar's three checks, the ablation and the study."""
    lines = [
        "| motion | seeds, env steps | CONTACTMimic on | off | CIs apart | terminated on / off | "
        "MPJPE root-rel. vs keypoint (mm) | no-aug on / off | free prop moved on / off (lifted) (m) | the study |",
        "|---|---|---:|---:|---|---:|---:|---:|---:|---|",
    ]
    for row in rows:
        name = row["motion"].replace("_", " ")
        if not row["run"] or "contactmimic" not in row:
            status = "not run" if not row["run"] else "no CONTACTMimic row in its results"
            lines.append(f"| {name} | {status} | - | - | - | - | - | - | - | {row['study']} |")
            continue
        cm, kp, na = row["contactmimic"], row.get("keypoint"), row.get("noaug")
        term = " / ".join(f"{t:.2f}" for t in cm["terminated"])
        kp_mm = f"{kp['mpjpe_root_mm']:.0f}" if kp and kp["mpjpe_root_mm"] is not None else "-"
        mpjpe = f"{cm['mpjpe_root_mm']:.0f} vs {kp_mm}" if cm["mpjpe_root_mm"] is not None else "-"
        ablation = f"{na['on']['mean']:.2f} / {na['off']['mean']:.2f}" if na and na["on"] and na["off"] else "-"
        disp = cm["displacement"]
        disp_s = " / ".join(f"{d:.2f}" for d in disp) if all(d is not None for d in disp) else "-"
        lift = cm.get("lift", [None, None])
        if disp_s != "-" and all(d is not None for d in lift):
            disp_s += " (" + " / ".join(f"{d:.2f}" for d in lift) + ")"
        deploy = ", deployable" if row["deployable"] else ""
        meets = row["meets"]
        never = "never reached (every episode ends before the clip's first contact)"
        on_s, off_s = (_share(cm["on"]), _share(cm["off"])) if cm["on"] else (never, "-")
        lines.append(
            f"| {name} | {_seeds(row)}, {row['env_steps'] / 1e6:.2f} M{deploy} | {on_s} | "
            f"{off_s} | {_yes(meets['apart'])} | {term} ({_yes(meets['terminated'])}) | "
            f"{mpjpe} ({_yes(meets['mpjpe'])}) | {ablation} | {disp_s} | {row['study']} |"
        )
    return "\n".join(lines) + "\n"


def ten_summary(results_root: Path, motions: list[str], recipe: str | None = None) -> tuple[list[dict], str]:
    """Rows and the markdown table for ``motions`` from ``results_root/contact_<motion>/results.json``, or from
    ``contact_<motion>/<recipe>/results.json`` when ``recipe`` names a later recipe's subfolder."""
    if recipe is not None and (not recipe or Path(recipe).name != recipe or recipe in (".", "..")):
        raise ConfigError(f"recipe {recipe!r}: give one subfolder name of contact_<motion>/ (e.g. envs256_sym).")
    rows = []
    for motion in motions:
        path = results_root / f"contact_{motion}" / (recipe or "") / "results.json"
        results = None
        if path.is_file():
            with reading(path, "contact-protocol results file (bench contactmimic's results.json)"):
                results = json.loads(path.read_text())
        rows.append(summary_row(motion, results))
    return rows, summary_markdown(rows)
