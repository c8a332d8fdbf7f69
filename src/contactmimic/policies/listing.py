"""The shipped policies as one readable table: what each is, how long it trained and what its record
says it scored, so a user picks one without reading twelve JSON records (``contactmimic policies``;
``--json`` prints the records whole)."""

from __future__ import annotations

from pathlib import Path

COLUMNS = (
    "name",
    "task",
    "env steps (M)",
    "MB",
    "shipped",
    "pairs on / off",
    "terminated on / off",
    "MPJPE root-rel. on (mm)",
)
"""The table's header. The figures are the record's kicked-start protocol (training's start noise,
16 episodes per condition, 64 for the checkpoints chosen by the ten-motion study's rule from its fifth motion on,
original keypoints); a policy whose record has none (the hand's demo
policies) shows ``-`` there."""


def _pair(on: float | None, off: float | None) -> str:
    if on is None or off is None:
        return "-"
    return f"{on:.2f} / {off:.2f}"


def policy_row(name: str, path: Path, record: dict) -> tuple[str, ...]:
    """One table row from a shipped policy's file and JSON record."""
    kicked = (record.get("results") or {}).get("kicked") or {}
    on, off = kicked.get("original-on", {}), kicked.get("original-off", {})
    steps = record.get("env_steps")
    mpjpe = on.get("mpjpe_root_mm")
    return (
        name,
        record.get("task", "-"),
        f"{steps / 1e6:.2f}" if steps is not None else "-",
        f"{path.stat().st_size / 1e6:.2f}",
        record.get("shipped", "-"),
        _pair(on.get("contact_steps_motion"), off.get("contact_steps_motion")),
        _pair(on.get("terminated"), off.get("terminated")),
        f"{mpjpe:.0f}" if mpjpe is not None else "-",
    )


def policy_table(rows: list[tuple[str, ...]]) -> str:
    """A Markdown table (aligned columns, so it reads in a terminal as well as in a document)."""
    table = [COLUMNS, *rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(COLUMNS))]

    def line(cells: tuple[str, ...]) -> str:
        return "| " + " | ".join(cell.ljust(width) for cell, width in zip(cells, widths, strict=True)) + " |"

    rule = "|" + "|".join("-" * (width + 2) for width in widths) + "|"
    return "\n".join([line(COLUMNS), rule, *(line(row) for row in rows)])
