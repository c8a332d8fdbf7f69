"""Print the Markdown tables of one motion's results README from its committed JSON files.

Usage:
    .venv/bin/python scripts/motion_tables.py docs/results/contact_NAME/results.json \
        docs/results/contactmimic_ten/NAME.json

The figures in a results README are read off `results.json` (the contact protocol of the last
checkpoint) and the shipping record (`choose_checkpoint.py`'s candidates); typing them by hand is
where a digit goes wrong, so this prints them with the README's rounding. The prose around them
(what the policy does, what the curve says) is not generated.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def _fmt(metric: dict | None, digits: int, ci: bool) -> str:
    if metric is None:
        return "-"
    text = f"{metric['mean']:.{digits}f}"
    if ci:
        low, high = metric["ci95"]
        text += f" [{low:.{digits}f}, {high:.{digits}f}]"
    return text


def last_checkpoint_table(results: dict) -> str:
    """Command on / off on the original keypoints, with the CIs, and the free prop's motion."""
    rows = {(r["method"], r["condition"]): r["metrics"] for r in results["results"]}
    with_object = any(m.get("object_displacement") for m in rows.values())
    head = "| command | the motion's pairs | other pairs | MPJPE root-rel. (mm) | MPJPE global (mm) | terminated |"
    rule = "|---|---:|---:|---:|---:|---:|"
    if with_object:
        head += " free prop moved (m) | lifted (m) |"
        rule += "---:|---:|"
    lines = [head, rule]
    for method in results["methods"]:
        for command in ("on", "off"):
            m = rows.get((method, f"original-{command}"))
            if m is None:
                continue
            cells = [
                _fmt(m["contact_steps_motion"], 2, True),
                _fmt(m["contact_steps_other"], 2, True),
                _fmt(m["mpjpe_root_mm"], 0, True),
                _fmt(m["mpjpe_global_mm"], 0, True),
                _fmt(m["terminated"], 2, True),
            ]
            if with_object:
                cells += [_fmt(m.get("object_displacement"), 2, True), _fmt(m.get("object_lift"), 2, True)]
            label = command if len(results["methods"]) == 1 else f"{method}, {command}"
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def shipping_tables(record: dict) -> str:
    """The candidates' rule figures and the chosen checkpoint's figures from both starts."""
    lines = []
    for name, cand in record["candidates"].items():
        kicked = [cand["kicked"][f"original-{c}"]["terminated"] for c in ("on", "off")]
        still = [cand["still"][f"original-{c}"]["mpjpe_root_mm"] for c in ("on", "off")]
        lines.append(f"- `{name}`: {sum(kicked) / 2:.2f} / {sum(still) / 2:.0f} mm")
    lines += [
        "",
        "| start | command | the motion's pairs | other pairs | MPJPE root-rel. / global (mm) | terminated |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for start in ("kicked", "still"):
        for command in ("on", "off"):
            m = record[start][f"original-{command}"]
            pairs = f"{m['contact_steps_motion']:.2f}" if "contact_steps_motion" in m else "-"  # window never reached
            lines.append(
                f"| {start} | {command} | {pairs} | {m['contact_steps_other']:.2f} | "
                f"{m['mpjpe_root_mm']:.0f} / {m['mpjpe_global_mm']:.0f} | {m['terminated']:.2f} |"
            )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if len(argv) not in (1, 2):
        sys.stderr.write("usage: motion_tables.py RESULTS_JSON [SHIPPING_RECORD_JSON]\n")
        return 2
    for path in argv:
        if not Path(path).is_file():
            sys.stderr.write(f"motion_tables.py: no such file: {path}\n")
            return 2
    sys.stdout.write(last_checkpoint_table(json.loads(Path(argv[0]).read_text())) + "\n")
    if len(argv) == 2:
        record = json.loads(Path(argv[1]).read_text())
        if not isinstance(record, dict) or not {"candidates", "kicked", "still"} <= record.keys():
            sys.stderr.write(
                f"motion_tables.py: {argv[1]} is not a shipping record (choose_checkpoint.py's output: "
                "candidates, kicked, still)\n"
            )
            return 2
        sys.stdout.write("\n" + shipping_tables(record) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
