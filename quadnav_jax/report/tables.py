"""Markdown tables: the paper's results beside ours, then one table per experiment."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from quadnav_jax.report.extra_rows import _extra_rows, _nobattery_ratio
from quadnav_jax.report.formatting import _agent, _pct, _seeds_note, format_statistic
from quadnav_jax.report.paper import AGENT_FINAL, PAPER, PIDS, REFERENCE


def _final_success(experiment: Mapping[str, Any]) -> Mapping[str, Any] | None:
    """The final actor's success-rate statistic (None where the runs did not fly it)."""
    return ((experiment.get("controllers") or {}).get(AGENT_FINAL) or {}).get("success_rate")


def _never_reached(stat: Mapping[str, Any] | None) -> str:
    """The seeds of a per-seed success statistic that never succeeded ('none'; '-': not flown)."""
    if not stat or not stat.get("per_seed"):
        return "-"
    return ", ".join(seed for seed, value in stat["per_seed"].items() if value == 0.0) or "none"


def paper_rows(results: Mapping[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """Rows (experiment, quantity, paper, ours, notes) of the side-by-side table."""
    experiments = results["experiments"]
    rows: list[tuple[str, str, str, str, str]] = []

    def ours(
        name: str, stat_of, percent=False, digits=1, missing="not measured"
    ) -> tuple[str, str]:
        experiment = experiments.get(name, {})
        if experiment.get("status") != "ok":
            return "not run", ""
        stat = stat_of(experiment)
        text = format_statistic(stat, percent, digits)
        return (missing if text == "-" else text), _seeds_note(experiment, stat)

    def agent_success(name: str) -> tuple[str, str]:
        """The best actor's success, with the final actor's beside it where the runs flew it."""
        text, note = ours(name, lambda e: _agent(e).get("success_rate"), percent=True)
        final = _final_success(experiments.get(name, {}))
        if text != "not run" and final and final.get("mean") is not None:
            text = f"best {text}; final {format_statistic(final, percent=True)}"
        return text, note

    for name, label in (("goalA", "Goal A [-10, 10, 3]"), ("goalB", "Goal B [5, -10, 2]")):
        paper = PAPER["experiments"][name]
        rows.append(
            (
                label,
                "agent success rate",
                _pct(paper["success_rate"]),
                *agent_success(name),
            )
        )
        rows.append(
            (
                label,
                "agent battery used (successful episodes)",
                f"{paper['battery_used']:.3f}",
                *ours(name, lambda e: _agent(e).get("battery_used"), missing="no success"),
            )
        )
        bound = PAPER["straight_line_bound"][name]
        rows.append(
            (
                label,
                "agent battery / straight-line reference",
                f"{paper['battery_used'] / bound:.3f} (vs the analytic {bound})",
                *ours(
                    name,
                    lambda e: _agent(e).get("battery_ratio_to_reference"),
                    digits=3,
                    missing="no success",
                ),
            )
        )
    paper = PAPER["experiments"]["goalA_nobattery"]
    label = "DDPG without battery, goal A"
    rows.append(
        (
            label,
            "success rate",
            _pct(paper["success_rate"]),
            *agent_success("goalA_nobattery"),
        )
    )
    rows.append(
        (
            label,
            "battery used (successful episodes)",
            f"{paper['battery_used']:.2f}",
            *ours("goalA_nobattery", lambda e: _agent(e).get("battery_used"), missing="no success"),
        )
    )
    rows.append(
        (
            label,
            "no-battery / battery-aware battery",
            f"{paper['battery_used'] / PAPER['experiments']['goalA']['battery_used']:.3f} (the text: 'roughly 14%')",
            *_nobattery_ratio(results),
        )
    )
    for pid in PIDS:
        rows.append(
            (
                f"{pid.upper()} vs agent, goal A",
                f"{pid.upper()} battery / agent battery",
                f"{PAPER['pid_vs_agent_battery_ratio']:.3f}",
                *ours(
                    "goalA",
                    lambda e, p=pid: (e.get("ratios") or {}).get(f"{p}_vs_agent"),
                    digits=3,
                    missing="no common success",
                ),
            )
        )
        rows.append(
            (
                f"{pid.upper()} vs agent, goal A",
                f"{pid.upper()} success rate",
                "'very sensitive to the initial state'",
                *ours(
                    "goalA",
                    lambda e, p=pid: ((e.get("controllers") or {}).get(p) or {}).get(
                        "success_rate"
                    ),
                    percent=True,
                ),
            )
        )

    def her(name: str) -> str:
        prob = experiments.get(name, {}).get("her_relabel_prob")
        return "" if prob is None else (f", HER {prob:g}" if prob else ", no HER")

    rows.append(
        (
            f"4 randomized goals (paper: HER; ours{her('multigoal4')})",
            "agent success rate",
            PAPER["experiments"]["multigoal4"]["outcome"],
            *agent_success("multigoal4"),
        )
    )
    rows.append(
        (
            f"any goal (beyond the paper{her('anygoal')})",
            "agent success rate",
            "-",
            *agent_success("anygoal"),
        )
    )
    rows += _extra_rows(results)
    return rows


def _markdown_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    escape = lambda cell: str(cell).replace("|", "\\|")  # noqa: E731
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(escape(c) for c in row) + " |" for row in rows]
    return lines


def has_runs(results: Mapping[str, Any]) -> bool:
    """Whether any experiment has training runs (else the tables would have no row of ours)."""
    return any(e.get("status") == "ok" for e in results["experiments"].values())


def format_markdown(results: Mapping[str, Any]) -> str:
    """results_table.md: the side-by-side table, per-experiment tables, figures with captions;
    without any training run, a line saying so in place of the tables."""
    made_by = (
        f"Made by `{results['command']}` on {results['created_utc']}"
        + (f" at commit {results['git_commit']}" if results.get("git_commit") else "")
        + f", from the run folders under `{results['runs_dir']}`."
    )
    if not has_runs(results):
        lines = [
            "# Results: the paper vs quadnav_jax",
            "",
            f"{made_by} `{results['runs_dir']}` holds no training run, so no table here sets "
            "the paper's results beside ours (results.json has the differentiable tools' "
            "numbers, under `extras`).",
            "",
        ]
        if results["warnings"]:
            lines += ["## Warnings", ""] + [f"- {w}" for w in results["warnings"]] + [""]
        return "\n".join(lines)
    lines = [
        "# Results: the paper vs quadnav_jax",
        "",
        f"{made_by} Intervals: 95% percentile bootstrap "
        "over training seeds (one seed: Wilson over its test episodes for rates, none for battery). "
        "Battery used averages the episodes that reached the goal; ratios between controllers are "
        f"paired on the episodes both reached. `agent` is each seed's best actor (best periodic "
        f"evaluation), `{AGENT_FINAL}` its actor at the end of training, on the same episodes.",
        "",
        "## The paper's results side by side",
        "",
        *_markdown_table(("experiment", "quantity", "paper", "ours", "notes"), paper_rows(results)),
        "",
    ]
    for name, experiment in results["experiments"].items():
        lines += [f"## {name}", ""]
        if experiment.get("status") != "ok":
            lines += ["not run", ""]
            continue
        lines.append(
            f"{_seeds_note(experiment)} (seeds {experiment['seeds']}), algo {experiment.get('algo')}, "
            f"physics {experiment.get('physics')}, eval_seed {experiment.get('eval_seed')}, "
            f"device {experiment.get('device')}."
        )
        lines.append("")
        rows = []
        for controller, stats in experiment["controllers"].items():
            if not stats:
                continue
            ratio = (experiment.get("ratios") or {}).get(f"{controller}_vs_agent")
            failures = ", ".join(
                f"{k} {v}" for k, v in stats["terminations"].items() if v and k != "success"
            )
            rows.append(
                (
                    controller,
                    format_statistic(stats["success_rate"], percent=True),
                    format_statistic(stats["battery_used"]),
                    format_statistic(stats["battery_ratio_to_reference"], digits=3),
                    format_statistic(ratio, digits=3) if ratio else "-",
                    format_statistic(stats["time_to_goal"], digits=2),
                    failures or "none",
                )
            )
        lines += _markdown_table(
            (
                "controller",
                "success rate",
                "battery used (successes)",
                f"battery / {REFERENCE}",
                "battery / agent (paired)",
                "time to goal (s)",
                "failures (all seeds)",
            ),
            rows,
        )
        if experiment.get("per_goal"):
            lines += ["", f"Agent per goal (best actor; final: {AGENT_FINAL}):", ""]
            lines += _markdown_table(
                (
                    "goal",
                    "success rate, best",
                    "success rate, final",
                    "battery used (successes, best)",
                    "seeds never reaching it (best)",
                    "seeds never reaching it (final)",
                ),
                [
                    (
                        goal,
                        format_statistic(e["success_rate"], percent=True),
                        format_statistic(e.get("final_success_rate"), percent=True),
                        format_statistic(e["battery_used"]),
                        _never_reached(e["success_rate"]),
                        _never_reached(e.get("final_success_rate")),
                    )
                    for goal, e in experiment["per_goal"].items()
                ],
            )
        lines.append("")
    if results["figures"]:
        lines += ["## Figures", ""]
        for file_name, figure in results["figures"].items():
            lines += [
                f"![{figure['title']}]({file_name})",
                "",
                f"*{figure['caption']}* Made by `{results['command']}` from "
                + ", ".join(f"`{s}`" for s in figure["sources"])
                + ".",
                "",
            ]
    if results.get("missing_figures"):
        lines += (
            ["Figures not drawn:", ""] + [f"- {line}" for line in results["missing_figures"]] + [""]
        )
    if results["warnings"]:
        lines += ["## Warnings", ""] + [f"- {w}" for w in results["warnings"]] + [""]
    return "\n".join(lines)
