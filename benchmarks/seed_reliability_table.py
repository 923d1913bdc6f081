"""BENCHMARKS.md's seed-reliability table (benchmarks/tables.py): per configuration the best and
the final actor's seeds solved and success over seeds, then, for the multi-goal rows, the goals
each seed never reached. Rows written before the final actor was tested, or before the evaluations
lost after solving were counted, show '-' there."""

from __future__ import annotations

from benchmarks.formatting import markdown_table


def _num(value, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _success(row: dict, prefix: str) -> str:
    """'mean [low, high]' of one actor's success over seeds ('-' where it was not measured)."""
    if row.get(f"{prefix}success_mean") is None:
        return "-"
    low, high = row[f"{prefix}success_ci95"]
    return f"{row[f'{prefix}success_mean']:.2f} [{low:.2f}, {high:.2f}]"


def _solved(row: dict, prefix: str) -> str:
    count = row.get(f"{prefix}seeds_solved")
    return "-" if count is None else f"{count}/{row['num_seeds']}"


def _collapsed(row: dict) -> str:
    if "collapsed_seeds" not in row:
        return "-"
    return ", ".join(str(s) for s in row["collapsed_seeds"]) or "none"


def _lost(row: dict) -> str:
    """'seed: evaluations' for each seed whose periodic evaluation fell below solved after its
    first solve ('none' if no seed's did; '-' for rows written before it was counted)."""
    if "evaluations_lost_after_solving" not in row:
        return "-"
    lost = zip(row["seeds"], row["evaluations_lost_after_solving"])
    return ", ".join(f"{seed}: {count}" for seed, count in lost if count) or "none"


def _never_reached(row: dict) -> str | None:
    """One line per multi-goal row: the goals each seed's best and final actor never reached."""
    if not row.get("goals"):
        return None
    configuration = f"`{row['overrides']}`" if row["overrides"] else "defaults"
    parts = []
    for actor, prefix in (("best", ""), ("final", "final_")):
        missed = row.get(f"{prefix}goals_never_reached") or {}
        seeds = [f"seed {seed}: {' '.join(goals)}" for seed, goals in missed.items() if goals]
        parts.append(
            f"{actor} actor: " + ("; ".join(seeds) if seeds else "every seed reaches every goal")
        )
    return f"- {row['experiment']}, {configuration}, goals never reached. " + ". ".join(parts) + "."


def render_seed_reliability(rows: list[dict]) -> list[str]:
    """The table of seed_reliability's rows and the multi-goal notes below it."""
    table = [
        [
            r.get("experiment", "-"),
            f"`{r['overrides']}`" if r["overrides"] else "(defaults, MJX)",
            _solved(r, ""),
            _solved(r, "final_"),
            _success(r, ""),
            _success(r, "final_"),
            _collapsed(r),
            _lost(r),
            _num(r.get("battery_solved_mean")),
            "-" if r.get("first_solve_median") is None else f"{r['first_solve_median']:,.0f}",
            _num(r.get("compile_s"), 0),
            _num(r.get("train_s"), 0),
            r.get("call", ""),
        ]
        for r in rows
    ]
    blocks = [
        markdown_table(
            [
                "experiment",
                "configuration",
                "seeds solved, best",
                "seeds solved, final",
                "success over seeds, best [95% CI]",
                "success over seeds, final [95% CI]",
                "solved by best, not by final",
                "seed: periodic evaluations lost after its first solve",
                "battery, solving seeds (best)",
                "median transitions to the first solved evaluation",
                "compile s",
                "train s",
                "run",
            ],
            table,
        )
    ]
    notes = [line for line in map(_never_reached, rows) if line]
    if notes:
        blocks.append("\n".join(notes))
    return blocks
