"""The DragMesh-2 report: markdown tables and matplotlib plots from a saved results JSON.

Rendering reads only the JSON, so a report can be remade (or restyled) without re-running anything.
"""

from __future__ import annotations

from pathlib import Path

from contactmimic.atomic import replacing
from contactmimic.eval.articulated import MODES, load_results

STUDY_TARGETS = {1.0: 0.89, 2.0: 0.80, 4.0: 0.56}
"""PICA's deterministic success averaged over the seven objects in the DragMesh-2 study, by damping
multiplier, at the reference learning budget (64 worlds x 32 steps x 150 iterations)."""
STUDY_STATE_ONLY = {1.0: 0.58, 2.0: 0.44, 4.0: 0.27}
"""State-only PPO's deterministic success in the study, by damping multiplier."""
REFERENCE_BUDGET = {"iterations": 150, "num_envs": 64, "num_steps_per_env": 32}
STUDY_ROBUSTNESS = {
    "pica": {"worst": 0.56, "clip": "~0.45", "detached": "0.43"},
    "state_only": {"worst": 0.27, "clip": "> 0.9", "detached": "~0.90"},
}
"""The study's robustness figures at x4 (read from its figures: worst-case success over the dampings,
the share of saturated action components, the share of episodes that lose the handle)."""


def _fmt(est: dict, digits: int = 2) -> str:
    lo, hi = est["ci95"]
    return f"{est['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _labels(results: dict) -> dict[str, str]:
    """Each method's row label: its name, and where the learned methods do not all hold the same
    seeds (a file joined from a complete study and a sweep part-way) the seeds a learned method's
    figures are over. The scripted baselines (no stochastic mode) have no training seed and keep
    their name."""
    seeds = results.get("seeds", {})
    learned = [m for m, modes in results["summary"].items() if "stochastic" in modes and m in seeds]
    most = max((len(seeds[m]) for m in learned), default=0)
    label = {m: m for m in results["summary"]}
    for method in learned:
        own = seeds[method]
        if len(own) < most:
            label[method] = f"{method} (seed{'s' if len(own) > 1 else ''} {', '.join(map(str, own))})"
    return label


def study_table(results: dict) -> str:
    """Methods x damping, deterministic and stochastic: success (demo definition), averaged over objects."""
    labels = _labels(results)
    levels = [str(float(d)) for d in results["damping_levels"]]
    head = "| method | " + " | ".join(f"{m[:3]} x{float(d):g}" for m in MODES for d in levels) + " | worst (det) |"
    sep = "|---|" + "---:|" * (len(levels) * len(MODES) + 1)
    rows = [head, sep]
    for method, modes in results["summary"].items():
        cells = []
        for mode in MODES:
            by = modes.get(mode, {}).get("by_damping", {})
            cells += [_fmt(by[d]["success_demo"]) if d in by else "-" for d in levels]
        worst = modes.get("deterministic", {}).get("worst_case_success_demo")
        rows.append(f"| {labels[method]} | " + " | ".join(cells) + f" | {'-' if worst is None else f'{worst:.2f}'} |")
    return "\n".join(rows)


def target_lines(results: dict) -> list[str]:
    """PICA against the study's figures and against state-only PPO at the largest damping, said
    plainly (met or not met, on the means; overlapping CIs are named)."""
    summary = results["summary"]
    if "pica" not in summary:
        return []
    by = summary["pica"].get("deterministic", {}).get("by_damping", {})
    lines = []
    if results.get("training") != REFERENCE_BUDGET or len(results.get("objects", [])) != 7:
        lines.append(
            "- This run's objects or learning budget are not the study's (seven objects, 64 worlds x "
            "32 steps x 150 iterations): the comparison is for orientation only."
        )
    state_only = summary.get("state_only", {}).get("deterministic", {}).get("by_damping", {})
    ceiling = summary.get("adaptive", {}).get("deterministic", {}).get("by_damping", {})
    for level, target in STUDY_TARGETS.items():
        if str(level) in by:
            est = by[str(level)]["success_demo"]
            verdict = "met" if est["mean"] >= target else "**not met**"
            line = f"- x{level:g}: PICA {_fmt(est)} against the study's {target:.2f}: {verdict}"
            if str(level) in state_only:
                line += (
                    f"; state-only {_fmt(state_only[str(level)]['success_demo'])} against the study's "
                    f"{STUDY_STATE_ONLY[level]:.2f}"
                )
            if str(level) in ceiling:
                top = ceiling[str(level)]["success_demo"]["mean"]
                line += f"; the adaptive scripted controller's ceiling {top:.2f}"
            lines.append(line + ".")
    top = str(max(float(d) for d in results["damping_levels"]))
    other = summary.get("state_only", {}).get("deterministic", {}).get("by_damping", {}).get(top)
    if other is not None and top in by:
        mine, theirs = by[top]["success_demo"], other["success_demo"]
        verdict = "met" if mine["mean"] > theirs["mean"] else "**not met**"
        overlap = mine["ci95"][0] <= theirs["ci95"][1] and theirs["ci95"][0] <= mine["ci95"][1]
        lines.append(
            f"- PICA above state-only PPO at x{float(top):g}: {_fmt(mine)} against {_fmt(theirs)}: "
            f"{verdict}" + (" (the CIs overlap)." if overlap else ".")
        )
    return lines


def robustness_table(results: dict) -> str:
    """Per method at the largest damping, deterministic: the study's robustness figures (worst-case
    success over the dampings, clip0.99, detachment), the range reading and the mean handle force
    (over objects), beside the study's figures where it gives them."""
    top = str(max(float(d) for d in results["damping_levels"]))
    head = (
        f"| method | worst-case success | clip0.99 at x{float(top):g} | detached at x{float(top):g} | "
        f"success (range) at x{float(top):g} | handle force (N) | the study: worst / clip0.99 / detached |"
    )
    rows = [head, "|---|---:|---:|---:|---:|---:|---|"]
    labels = _labels(results)
    for method, modes in results["summary"].items():
        det = modes.get("deterministic")
        if det is None or top not in det["by_damping"]:
            continue
        cell = det["by_damping"][top]
        forces = [
            r["metrics"]["handle_force"]["mean"]
            for r in results["results"]
            if r["method"] == method and r["mode"] == "deterministic" and str(float(r["damping"])) == top
        ]
        study = STUDY_ROBUSTNESS.get(method)
        rows.append(
            f"| {labels[method]} | {det['worst_case_success_demo']:.2f} | {_fmt(cell['saturation'], 3)} | "
            f"{_fmt(cell['detached'])} | {_fmt(cell['success_range'])} | "
            f"{sum(forces) / max(len(forces), 1):.0f} | "
            + (f"{study['worst']:.2f} / {study['clip']} / {study['detached']}" if study else "-")
            + " |"
        )
    return "\n".join(rows)


ROBUSTNESS_NOTES = (
    "- **clip0.99 is not the study's quantity here.** Every joint's gain is chosen so that |a| = 1 is "
    "exactly its effort limit, so force grows linearly up to the bound and a saturated action is a "
    "maximal force. Under the reference's gains a wrist slide reaches its 1000 N limit at |a| = 0.2 and "
    "a finger its limit at |a| ~ 0.01, so an action at the bound adds no force and a policy can sit "
    "there for free: its clip0.99 counts that, ours counts force at the limit.",
    "- **Handle force**: the learned policies hold and pull the handle with the force in the table "
    "(squeeze and pull together). An adult opens a drawer or a door with tens of newtons and pulls "
    "with a few hundred at most; nothing in the reward asks for a human's force.",
)


def curve_table(results: dict) -> str:
    """Success by checkpoint per method, and how often the last checkpoint's outcome was the first's."""
    summary = results["curve"]["summary"]
    its = sorted({int(it) for m in summary.values() for it in m["success_by_iteration"]})
    rows = [
        "| method | " + " | ".join(f"it {it}" for it in its) + " | decided at start | learned | lost |",
        "|---|" + "---:|" * (len(its) + 3),
    ]
    for method, m in summary.items():
        cells = [
            f"{m['success_by_iteration'][str(it)]:.2f}" if str(it) in m["success_by_iteration"] else "-" for it in its
        ]
        rows.append(
            f"| {method} | " + " | ".join(cells) + f" | {m['decided_at_start']:.2f} | "
            f"{m['learned']:.2f} | {m['lost']:.2f} |"
        )
    return "\n".join(rows)


def object_tables(results: dict) -> str:
    out = []
    for obj in results["objects"]:
        out.append(f"### {obj}\n")
        out.append(
            "| method | mode | damping | success (demo) | success (range) | detached | final opening | "
            "handle force (N) | clip0.99 | length |"
        )
        out.append("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
        for r in results["results"]:
            if r["object"] != obj:
                continue
            m = r["metrics"]
            out.append(
                f"| {r['method']} | {r['mode'][:3]} | x{r['damping']:g} | {_fmt(m['success_demo'])} | "
                f"{_fmt(m['success_range'])} | {_fmt(m['detached'])} | {m['final_opening']['mean']:.2f} | "
                f"{m['handle_force']['mean']:.1f} | {m['saturation']['mean']:.3f} | "
                f"{m['length']['mean']:.0f} |"
            )
        out.append("")
    return "\n".join(out)


MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<")
LINESTYLES = ("-", "--", "-.", ":")
VARIANT_LINESTYLES = {"": "-", "_ema": "--", "_last": ":"}
"""A method's checkpoint variants (best, EMA actions, last) share its colour and marker and differ by
line style, so a plot of seven learned methods x three variants plus the baselines reads by method."""


def _base_and_variant(method: str) -> tuple[str, str]:
    for suffix in ("_ema", "_last"):
        if method.endswith(suffix):
            return method[: -len(suffix)], suffix
    return method, ""


def _styles(methods: list[str]) -> dict[str, dict]:
    """matplotlib style per method: colour and marker per base method (tab10, then tab20's light
    halves past ten), line style per variant."""
    import matplotlib

    bases = list(dict.fromkeys(_base_and_variant(m)[0] for m in methods))
    colors = list(matplotlib.colormaps["tab10"].colors) + list(matplotlib.colormaps["tab20"].colors[1::2])
    styles = {}
    for method in methods:
        base, variant = _base_and_variant(method)
        k = bases.index(base)
        styles[method] = {
            "color": colors[k % len(colors)],
            "marker": MARKERS[k % len(MARKERS)],
            "linestyle": VARIANT_LINESTYLES[variant],
        }
    return styles


def plot(results: dict, out_dir: Path) -> list[Path]:
    """Success versus damping per method (deterministic, with CIs); saturation and detachment bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    levels = [float(d) for d in results["damping_levels"]]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    methods = list(results["summary"])
    styles = _styles(methods)
    for k, (method, modes) in enumerate(results["summary"].items()):
        by = modes.get("deterministic", {}).get("by_damping", {})
        xs = [d for d in levels if str(d) in by]
        means = [by[str(d)]["success_demo"]["mean"] for d in xs]
        lows = [means[i] - by[str(d)]["success_demo"]["ci95"][0] for i, d in enumerate(xs)]
        highs = [by[str(d)]["success_demo"]["ci95"][1] - means[i] for i, d in enumerate(xs)]
        # methods that tie (the scripted ceilings at 1.00) would hide each other: each gets its own
        # small shift along the (log) damping axis
        shift = 2 ** (0.06 * (k - (len(methods) - 1) / 2))
        ax.errorbar(
            [x * shift for x in xs], means, yerr=[lows, highs], capsize=3, label=method, alpha=0.9, **styles[method]
        )
    ax.set_xscale("log", base=2)
    ax.set_xticks(levels, [f"x{d:g}" for d in levels])
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("joint damping multiplier")
    ax.set_ylabel("success (half the demo's opening)")
    ax.set_title("Deterministic success vs damping (95 % CI)")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    success_png = out_dir / "success_vs_damping.png"
    fig.savefig(success_png, dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, metric, title in (
        (axes[0], "saturation", "action saturation (clip0.99)"),
        (axes[1], "detached", "detachment rate"),
    ):
        width = 0.8 / max(len(levels), 1)
        for j, d in enumerate(levels):
            vals = [
                results["summary"][m]
                .get("deterministic", {})
                .get("by_damping", {})
                .get(str(d), {})
                .get(metric, {})
                .get("mean", 0.0)
                for m in methods
            ]
            ax.bar([i + j * width for i in range(len(methods))], vals, width, label=f"x{d:g}")
        ax.set_xticks(
            [i + width * (len(levels) - 1) / 2 for i in range(len(methods))],
            methods,
            rotation=30,
            ha="right",
            fontsize=8,
        )
        ax.set_title(title)
        if metric == "detached":
            ax.set_ylim(0.0, 1.0)
        ax.legend(fontsize=7)
    fig.tight_layout()
    bars_png = out_dir / "saturation_detachment.png"
    fig.savefig(bars_png, dpi=120)
    plt.close(fig)
    pngs = [success_png, bars_png]
    if "curve" in results:
        fig, ax = plt.subplots(figsize=(6, 4))
        curve_styles = _styles(list(results["curve"]["summary"]))
        for k, (method, m) in enumerate(results["curve"]["summary"].items()):
            its = sorted(int(it) for it in m["success_by_iteration"])
            style = curve_styles[method] | {"linestyle": LINESTYLES[k % len(LINESTYLES)]}
            ax.plot(its, [m["success_by_iteration"][str(it)] for it in its], label=method, alpha=0.9, **style)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("training iteration of the checkpoint")
        ax.set_ylabel("success (half the demo's opening)")
        ax.set_title(f"Deterministic success by checkpoint (x{results['curve']['damping']:g})")
        ax.legend(fontsize=8)
        fig.tight_layout()
        pngs.append(out_dir / "success_by_iteration.png")
        fig.savefig(pngs[-1], dpi=120)
        plt.close(fig)
    return pngs


def write_report(
    results_path: str | Path,
    out: str | Path | None = None,
    *,
    video: str | None = None,
    command: str | None = None,
    wall_s: float | None = None,
) -> Path:
    """Write ``report.md`` (and its plots) next to the results JSON, or to ``out``."""
    results_path = Path(results_path)
    results = load_results(results_path)
    out = Path(out) if out is not None else results_path.parent / "report.md"
    pngs = plot(results, out.parent)
    lines = ["# DragMesh-2 benchmark report", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    lines += [
        f"Date {results['date']}, MuJoCo {results['mujoco_version']}, torch {results['torch_version']}, "
        f"backend {results['backend']}, solver {results['solver']}.",
        f"Objects: {', '.join(results['objects'])}. Episodes per cell: {results['episodes']}. "
        f"Seeds: {results['seeds']}.",
        f"Success definitions: demo = {results['success_definitions']['demo']}; "
        f"range = {results['success_definitions']['range']}.",
        "Means with 95 % hierarchical bootstrap CIs over seeds and episodes."
        + (
            f" Wall time of the command that wrote this report: {wall_s / 60:.1f} min (a continued run counts "
            "only its last part)."
            if wall_s
            else ""
        ),
        "",
        "## Success (demo definition), averaged over objects",
        "",
        study_table(results),
        "",
        *[f"![{p.stem}]({p.name})" for p in pngs[:2]],
        "",
    ]
    targets = target_lines(results)
    if targets:
        lines += ["## Against the study's targets", "", *targets, ""]
    lines += ["## Robustness (deterministic)", "", robustness_table(results), "", *ROBUSTNESS_NOTES, ""]
    if "coverage" in results:
        lines += [
            "## Coverage",
            "",
            "Finished units (one training evaluated, or one baseline) behind each "
            "method's figures; a method short of its units is averaged over fewer objects or seeds.",
            "",
            "| method | units done | of |",
            "|---|---:|---:|",
            *[f"| {m} | {c['done']} | {c['of']} |" for m, c in results["coverage"].items()],
            "",
        ]
    if "curve" in results:
        lines += [
            "## Learning curves",
            "",
            f"Every saved checkpoint, one deterministic episode per object at damping "
            f"x{results['curve']['damping']:g} (episodes from the reference grasp are identical), success "
            "averaged over seeds and objects. *Decided at start*: the fraction of (seed, object) pairs "
            "whose last checkpoint succeeds exactly when the first did; *learned* / *lost*: failed first "
            "and succeeded last / the reverse.",
            "",
            curve_table(results),
            "",
            *[f"![{p.stem}]({p.name})" for p in pngs[2:]],
            "",
        ]
    if video:
        lines += [f"Video: [{Path(video).name}]({Path(video).name})", ""]
    lines += ["## Per object", "", object_tables(results)]
    with replacing(out) as tmp:
        Path(tmp).write_text("\n".join(lines))
    return out
