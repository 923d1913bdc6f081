"""The energy section in Markdown (the numbers of report.energy), and its place in RESULTS.md:
the text between two marker comments, rewritten on each run of the report."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from quadnav_jax.report.energy import LEAST_ENERGY_LABEL, STUDY_COMMAND
from quadnav_jax.report.formatting import _num, format_statistic

TITLE = "## Energy under a physical power model (beyond the paper)"
BEGIN = "<!-- energy section: written by python -m quadnav_jax.report, edits are overwritten -->"
END = "<!-- end of the energy section -->"
POWER_FIGURE = "energy_power_curve.png"
SPEED_FIGURE = "energy_speed_profiles.png"
REPORT_COMMAND = "python -m quadnav_jax.report report.runs=runs/ report.out=results/ report.results_md=RESULTS.md"
MIN_SEEDS = 5  # the study's design (docs/energy.md, "The study")
DIGITS = {"battery_used": 2, "electrical_energy_kj": 2, "time_to_goal_s": 1, "cruise_speed_mps": 1}


def _row(label: str, stats: Mapping[str, Any]) -> str:
    cells = [label, format_statistic(stats.get("success_rate"), percent=True)]
    cells += [format_statistic(stats.get(m), digits=d) for m, d in DIGITS.items()]
    return "| " + " | ".join(cells) + " |"


def _bound_row(bound: Mapping[str, Any] | None) -> str:
    label = "lower bound (open-loop plan replayed in the env)"
    if not bound:
        return f"| {label} | not run | - | - | - | - |"
    arrived = {True: "arrived", False: "did not arrive", None: "-"}[bound.get("success")]
    cruise = _num(bound.get("cruise_speed_mps"))
    if bound.get("analytic_least_energy_speed_mps") is not None:
        cruise += f" (analytic least-energy speed {bound['analytic_least_energy_speed_mps']:.2f})"
    cells = [
        label,
        arrived,
        _num(bound.get("battery_used"), 2),
        "not recorded",
        _num(bound.get("time_to_goal_s")),
        cruise,
    ]
    return "| " + " | ".join(cells) + " |"


def answer_line(answer: Mapping[str, Any] | None) -> str:
    """Does the battery-aware agent use measurably less energy than the no-battery one?"""
    question = (
        "**Does the battery-aware agent use measurably less energy than the no-battery one?** "
    )
    if answer is None:
        return question + "Not answered: the evaluations lack one of the two agents."
    stat, metric = answer["difference"], answer["metric"]
    unit = "kJ of electrical energy" if metric == "electrical_energy_kj" else "battery units"
    if answer["verdict"] == "no common success":
        return question + "Not answered: in no seed did both agents reach the goal on an episode."
    low, high = stat["ci95"] or (None, None)
    amount = f"{abs(stat['mean']):.3f} {unit} per flight"
    if answer["relative"] is not None:
        amount += f" ({100 * abs(answer['relative']):.1f}% of the no-battery agent's)"
    interval = (
        "no interval (one seed)"
        if low is None
        else f"95% CI of the difference [{low:.3f}, {high:.3f}]"
    )
    verdict = {
        "less": f"Yes: {amount} less",
        "more": f"No: it uses {amount} more",
        "no measurable difference": f"No measurable difference: {stat['mean']:+.3f} {unit}",
        "one seed": f"Not measurable with one seed: {stat['mean']:+.3f} {unit}",
    }[answer["verdict"]]
    note = (
        ""
        if metric == "electrical_energy_kj"
        else " (these evaluations did not record electrical energy; battery used compared)"
    )
    return (
        f"{question}{verdict}; {interval}, battery-aware minus no-battery, per seed the mean over "
        f"the episodes both agents completed, {stat['n_seeds']} seed(s){note}."
    )


def _validation_lines(curve: Mapping[str, Any] | None) -> list[str]:
    if not curve:
        return [
            "Validation curve: not found (`python -m benchmarks.energy_validation --curve-json "
            "results/energy/validation.json`).",
            "",
        ]
    return [
        f"Validation (`{curve.get('source')}`): hover {curve['hover_power_w']:.1f} W (momentum "
        f"theory); least power {curve['least_power_w']:.1f} W at "
        f"{curve['least_power_speed_mps']:.1f} m/s; least energy per metre "
        f"{curve['least_energy_j_per_m']:.2f} J/m at {curve['least_energy_speed_mps']:.2f} m/s "
        "(closed form; the simulator's flown points are in the figure).",
        "",
    ]


def energy_section(
    study: Mapping[str, Any], figure_prefix: str = "", figures: Sequence[str] = ()
) -> str:
    """The section: table, answer, validation and figures (`figures`: the file names drawn,
    linked as `figure_prefix` + name), or the command to run where the study is missing."""
    lines = [TITLE, ""]
    if study.get("status") != "ok":
        lines += [
            f"The energy study has not been run (no seed<S>/trajectories.npz under "
            f'{study.get("folder")}). Run `{STUDY_COMMAND}` (docs/energy.md, "The study"; it '
            f"writes results/energy), then `{REPORT_COMMAND}`.",
            "",
        ]
        return "\n".join(lines)
    seeds = study["seeds"]
    lines += [
        f'Experiment `energy_long` (docs/energy.md, "The experiment family"), from '
        f"`{study['folder']}`: {len(seeds)} seed(s) x {study.get('episodes_per_seed')} episodes, "
        f"{study.get('physics')} physics, {study.get('device')}, {study.get('created_utc')}. "
        "Mean over seeds [95% bootstrap interval over seeds]; battery used (of 200), electrical "
        "energy, time to goal and cruise speed (the mean speed over the middle half of the path) "
        "over the successful episodes. Every controller of a seed flew the same episodes.",
        "",
    ]
    if len(seeds) < MIN_SEEDS:
        lines += [f"**Only {len(seeds)} seed(s): the study asks for at least {MIN_SEEDS}.**", ""]
    lines += [
        "| controller | success | battery used | electrical energy (kJ) | time to goal (s) "
        "| mean cruise speed (m/s) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for label, stats in study["controllers"].items():
        shown = (
            f"{label} (one evaluation: interval over episodes)"
            if label == LEAST_ENERGY_LABEL
            else label
        )
        lines.append(_row(shown, stats))
    lines += [_bound_row(study.get("lower_bound")), "", answer_line(study.get("answer")), ""]
    lines += _validation_lines(study.get("validation"))
    captions = {
        POWER_FIGURE: "Level-flight electrical power and energy per metre against speed",
        SPEED_FIGURE: (
            "Speed against time, the median over the episodes that reached the goal, per controller"
        ),
    }
    for name in figures:
        lines += [f"![{captions.get(name, name)}]({figure_prefix}{name})", ""]
    return "\n".join(lines)


def splice_section(path: str | Path, section: str, begin: str = BEGIN, end: str = END) -> Path:
    """Put `section` between the markers `begin` and `end` of `path` (appended with them where
    they are absent); the energy section's markers unless told others."""
    path = Path(path)
    text = path.read_text() if path.is_file() else ""
    block = f"{begin}\n{section.rstrip()}\n{end}"
    if begin in text and end in text.split(begin, 1)[1]:
        before, rest = text.split(begin, 1)
        text = before + block + rest.split(end, 1)[1]
    else:
        text = text.rstrip() + ("\n\n" if text else "") + block + "\n"
    path.write_text(text)
    return path
