"""RESULTS.md's seed-reliability section: every experiment's rows at its current defaults
(report.reliability), between two marker comments rewritten on each run of the report."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from quadnav_jax.report.energy_markdown import splice_section
from quadnav_jax.report.formatting import format_statistic
from quadnav_jax.report.reliability import (
    WITHOUT_HER,
    ShownRow,
    seeds_text,
    select_rows,
)

TITLE = "## Every experiment across seeds, current defaults"
BEGIN = (
    "<!-- seed-reliability section: written by python -m quadnav_jax.report from "
    "report.reliability, edits are overwritten -->"
)
END = "<!-- end of the seed-reliability section -->"
COMMAND = "python -m quadnav_jax.report report.results_md=RESULTS.md"
BENCHMARK = "python -m benchmarks.seed_reliability"
HEADER = (
    "experiment",
    "device, date",
    "physics",
    "seeds",
    "solved, best",
    "success, best [95% CI]",
    "solved, final",
    "success, final [95% CI]",
    "battery, solving seeds (best)",
    "overrides as run; note",
)


def _solved(numbers: Mapping[str, Any] | None) -> str:
    return "-" if numbers is None else f"{numbers['solved']}/{numbers['num_seeds']}"


def _success(numbers: Mapping[str, Any] | None) -> str:
    return "-" if numbers is None else format_statistic(numbers["success"], percent=True)


def table_row(shown: ShownRow) -> str:
    """One Markdown table row of a shown seed-reliability row."""
    row = shown.row
    experiment = shown.experiment
    if shown.variant == WITHOUT_HER:
        experiment += ", without HER (`her_relabel_prob=0`)"
    seeds = seeds_text(row["seeds"])
    if row.get("test_episodes"):
        seeds += f" (x {row['test_episodes']} episodes)"
    note = f"`{row['overrides']}`" if row.get("overrides") else "(none)"
    if row.get("call"):
        note += f"; {row['call']}"
    if row.get("git_commit"):
        note += f"; code of `{row['git_commit']}`"
    cells = [
        experiment,
        f"{shown.source.machine}, {shown.source.day}",
        row["physics"],
        seeds,
        _solved(shown.best),
        _success(shown.best),
        _solved(shown.final),
        _success(shown.final),
        format_statistic(shown.best["battery_solved"]),
        note,
    ]
    return "| " + " | ".join(cells) + " |"


def _never_reached_lines(shown: list[ShownRow]) -> list[str]:
    lines = []
    for item in shown:
        if not item.row.get("goals"):
            continue
        parts = []
        for actor, numbers in (("best", item.best), ("final", item.final)):
            if numbers is None:
                continue
            missed = numbers["goals_never_reached"]
            parts.append(
                f"{actor} actor: "
                + (
                    "; ".join(f"seed {seed}: {' '.join(goals)}" for seed, goals in missed.items())
                    or "every seed reaches every goal"
                )
            )
        lines.append(
            f"- {item.experiment} ({item.source.machine}, {item.source.day}), goals a seed never "
            f"reaches (0% of its episodes to that goal). " + ". ".join(parts) + "."
        )
    return lines


def reliability_section(folder: str | Path) -> str:
    """The section: the rule, the table of the rows at the current defaults in `folder`, the
    multi-goal rows' unreached goals, the rows left out and the experiments without a row."""
    selection = select_rows(folder)
    shown, left_out = selection["shown"], selection["left_out"]
    lines = [
        TITLE,
        "",
        f"Written by `{COMMAND}` from the seed-reliability runs (`{BENCHMARK}`: a configuration's "
        f"seeds trained at once, then each seed's best actor, from its best periodic evaluation, "
        f"and its final actor fly the same held-out episodes; files `{folder}/<day>_<device>.json`, "
        "the newest of each device in full in BENCHMARKS.md). Per seed the success over those episodes; "
        "solved: at or above the experiment's `solved_success`; success: the mean over seeds "
        "[95% bootstrap interval over seeds]; battery: used on the successful episodes, the mean "
        "[95% interval] over the seeds the best actor solved. The intervals are computed here "
        "from the per-seed lists.",
        "",
        "A row counts as an experiment's current defaults when its recorded overrides, composed "
        "now with `experiment=<name>`, give the config of `experiment=<name> "
        "env.physics=<its physics>` up to the keys that change neither training nor test "
        "(output folders, checkpoints, the progress bar, the compilation cache, the other tools' "
        "sections: `NOT_LEARNED_FIELDS` of quadnav_jax/report/reliability.py), or that config with `her_relabel_prob=0` beside an experiment that uses "
        "HER by default; and when what it recorded of its run fits that config: the transitions "
        "at its last periodic evaluation (the budget and the evaluation grid), the solved "
        "threshold and the test episodes. A row records its overrides, not the defaults of its "
        "day, so a default changed since it ran shows only through that record; a code change "
        "that no key names is not seen (the note of the run says what it knows). For each "
        "experiment, device and variant, the newest file holding such rows gives them.",
        "",
    ]
    if shown:
        lines += [
            "| " + " | ".join(HEADER) + " |",
            "| " + " | ".join("---" for _ in HEADER) + " |",
        ]
        lines += [table_row(item) for item in shown]
        lines.append("")
    never = _never_reached_lines(shown)
    if never:
        lines += never + [""]
    if left_out:
        lines.append(
            "Left out: rows whose overrides give today's defaults but whose record does not."
        )
        lines += [
            f"- {item.experiment}, `{item.source.path.name}`: {item.count} row"
            f"{'s' if item.count > 1 else ''}, {item.reason}."
            for item in left_out
        ]
        lines.append("")
    missing = [
        name for name in selection["experiments"] if not any(s.experiment == name for s in shown)
    ]
    if missing:
        lines += [
            "No row at today's defaults yet: "
            + ", ".join(f"`{name}`" for name in missing)
            + f" (`{BENCHMARK} --num-seeds 5 --experiments <name> --runs env.physics=rigid` "
            "writes one).",
            "",
        ]
    return "\n".join(lines)


def splice_reliability_section(path: str | Path, folder: str | Path) -> Path:
    """Put the section of `folder`'s rows between the markers of `path` (appended where absent)."""
    return splice_section(path, reliability_section(folder), begin=BEGIN, end=END)


def section_in(text: str) -> str | None:
    """The section as it stands between the markers of `text`; None where they are absent."""
    if BEGIN not in text or END not in text.split(BEGIN, 1)[1]:
        return None
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n")
