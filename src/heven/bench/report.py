"""Bench summaries: per method, overall and by size class, in the `--json` shape of
`heven bench`, how the episodes ended, and the Table-3-style report in Markdown."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from heven.core import SIZE_CLASSES

#: Columns of the report: (summary key, header, format).
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("episodes", "N", "{:d}"),
    ("sr", "SR %", "{:.1f}"),
    ("spl", "SPL", "{:.3f}"),
    ("d2g", "D2G m", "{:.2f}"),
    ("steps", "steps", "{:.0f}"),
    ("ce", "CE %", "{:.1f}"),
    ("search_time_s", "time s", "{:.1f}"),
    ("idle_fraction", "idle %", "{:.1f}"),
    ("tokens", "tokens", "{:.0f}"),
    ("vlm_s", "VLM s", "{:.1f}"),
)
_PERCENT = ("sr", "ce", "idle_fraction")

#: How an episode ended, as counted in a summary's "outcomes": a success; a STOP next to
#: another instance of the category (a category error) or elsewhere; the agent giving up; the
#: step limit; an error.
OUTCOMES: tuple[str, ...] = (
    "success",
    "stop_at_distractor",
    "stop_elsewhere",
    "gave_up",
    "step_limit",
    "error",
)


def outcome(row: dict) -> str:
    """The OUTCOMES entry of one result row."""
    if row["success"]:
        return "success"
    if row["end_reason"] == "stop":
        return "stop_at_distractor" if row["category_error"] else "stop_elsewhere"
    return row["end_reason"] if row["end_reason"] in OUTCOMES else "error"


def _means(rows: list[dict]) -> dict:
    """One group's figures (sr, ce and idle_fraction as fractions in [0, 1])."""
    n = len(rows)
    if n == 0:
        return {"episodes": 0}

    def mean(key: str) -> float:
        return float(sum(float(r[key]) for r in rows) / n)

    finite = [r["d2g"] for r in rows if math.isfinite(r["d2g"])]
    total = sum(r["search_time"]["total"] for r in rows)
    waiting = sum(r["search_time"]["waiting_vlm"] for r in rows)
    return {
        "episodes": n,
        "sr": mean("success"),
        "spl": mean("spl"),
        "d2g": sum(finite) / len(finite) if finite else math.inf,
        "steps": mean("steps"),
        "ce": mean("category_error"),
        "search_time_s": total / n,
        "idle_fraction": waiting / total if total > 0 else 0.0,
        "tokens": mean("vlm_tokens"),
        "vlm_s": mean("vlm_seconds"),
    }


def summarize(rows: Iterable[dict], methods: Sequence[str]) -> dict:
    """{"methods": {name: {...figures, "by_size": {size: {...figures}}}}} over result rows.

    idle_fraction: time standing still waiting for the VLM over the search time, summed over
    the episodes. d2g: over the episodes whose end is reachable. "outcomes" counts how the
    method's episodes ended (OUTCOMES).
    """
    rows = list(rows)
    summary: dict = {"methods": {}}
    for method in methods:
        mine = [r for r in rows if r["method"] == method]
        figures = _means(mine)
        figures["by_size"] = {
            size: _means([r for r in mine if r["size_class"] == size]) for size in SIZE_CLASSES
        }
        ended = [outcome(r) for r in mine]
        figures["outcomes"] = {name: ended.count(name) for name in OUTCOMES}
        summary["methods"][method] = figures
    return summary


def _cells(figures: dict) -> list[str]:
    cells = []
    for key, _, fmt in COLUMNS:
        value = figures.get(key)
        if value is None:
            cells.append("-")
            continue
        if key in _PERCENT:
            value = 100.0 * value
        cells.append(fmt.format(value) if math.isfinite(value) else "inf")
    return cells


def report_markdown(summary: dict, title: str = "HEVEN bench", command: str = "") -> str:
    """The summary as Markdown: one table overall, one per size class, then how the episodes
    ended."""
    header = "| method | " + " | ".join(h for _, h, _ in COLUMNS) + " |"
    rule = "|---" * (len(COLUMNS) + 1) + "|"
    lines = [f"# {title}", ""]
    if command:
        lines += ["```", command, "```", ""]
    groups = [("Overall", None)] + [(f"{s.capitalize()} objects", s) for s in SIZE_CLASSES]
    for name, size in groups:
        lines += [f"## {name}", "", header, rule]
        for method, figures in summary["methods"].items():
            group = figures if size is None else figures["by_size"][size]
            lines.append(f"| {method} | " + " | ".join(_cells(group)) + " |")
        lines.append("")
    names = [name.replace("_", " ") for name in OUTCOMES]
    lines += ["## How the episodes ended", "", "| method | " + " | ".join(names) + " |"]
    lines.append("|---" * (len(OUTCOMES) + 1) + "|")
    for method, figures in summary["methods"].items():
        counts = figures.get("outcomes", {})
        lines.append(f"| {method} | " + " | ".join(str(counts.get(n, 0)) for n in OUTCOMES) + " |")
    lines.append("")
    return "\n".join(lines)
