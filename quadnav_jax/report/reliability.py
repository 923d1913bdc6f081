"""The seed-reliability rows (benchmarks/seed_reliability.py's `<YYYYMMDD>_<device>.json` files)
at each experiment's current defaults, and their numbers over seeds.

A row records only the overrides it ran with, so the rule is: its overrides, composed now with
`experiment=<name>`, give the config of `experiment=<name> env.physics=<its physics>` (up to
`NOT_LEARNED_FIELDS`), or that config with HER off for an experiment that has HER on by default
(its without-HER companion); and what the row recorded of its run agrees with that config
(`recorded_mismatch`): a default changed after the row ran shows there, in the config the row
recorded (rows written since it records one) or as a budget or an evaluation grid of another
size. Per experiment, device and variant, the newest file with such a
row gives them. Every number shown is computed here from the per-seed lists (report/stats.py),
never copied from the row's own summary.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import shlex
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import ConfigError, RunConfig, replace
from quadnav_jax.report.paper import EXPERIMENTS, PAPER
from quadnav_jax.report.stats import seed_statistic
from quadnav_jax.training.loop import in_graph_schedule

DEFAULTS = "defaults"
WITHOUT_HER = "without HER"
"""The two variants shown: the defaults, and HER off beside an experiment whose defaults use it."""
NOT_LEARNED_FIELDS = (
    "seed",
    "num_seeds",
    "run_dir",
    "resume",
    "overwrite",
    "checkpoint_every_iterations",
    "checkpoint_every_seconds",
    "progress_bar",
    "compilation_cache_dir",
    "controllers",
    "agent_run",
    "nobattery_run",
    "out",
    "pid_tuned_path",
    "tune_pid",
    "lower_bound",
    "gradient_health",
    "apg",
    "video",
    "report",
)
"""RunConfig fields that change neither what the benchmark's seeds learn nor their test (the
seeds are the row's own list): left out when a row's config is compared with the defaults."""


@dataclasses.dataclass(frozen=True)
class ResultFile:
    """One `<YYYYMMDD>_<device>.json` of the benchmark."""

    path: Path
    device: str
    """The device part of the file name, e.g. cpu-intel-2core, nvidia-h100."""
    day: str
    """YYYY-MM-DD, from the file name."""
    machine: str
    """The machine in words, from the file's record."""
    rows: list[dict[str, Any]]


@dataclasses.dataclass(frozen=True)
class ShownRow:
    """A row at its experiment's current defaults, with the numbers computed from it."""

    experiment: str
    variant: str
    source: ResultFile
    row: dict[str, Any]
    best: dict[str, Any]
    final: dict[str, Any] | None
    """None where the row predates the benchmark's test of the final actor."""


@dataclasses.dataclass(frozen=True)
class LeftOut:
    """Rows of one experiment and file composing to the defaults, left out for one reason."""

    experiment: str
    source: ResultFile
    reason: str
    count: int


def _machine(record: Mapping[str, Any]) -> str:
    machine = record.get("machine") or {}
    if machine.get("accelerator"):
        count = machine.get("accelerator_count", 1)
        return machine["accelerator"] + (f" x{count}" if count > 1 else "")
    # The model, where recorded: seeds train differently on another vendor's CPU.
    model = f" ({machine['cpu']})" if machine.get("cpu") else ""
    return f"CPU{model}, {machine.get('cores', '?')} cores"


def read_result_files(folder: str | Path) -> list[ResultFile]:
    """Every `<YYYYMMDD>_<device>.json` of `folder`: by device (CPUs first), newest first."""
    if not Path(folder).is_dir():  # a missing input: FileNotFoundError, as the report's others
        raise FileNotFoundError(
            f"report.reliability={str(folder)!r} is not a folder: give the folder of "
            "benchmarks/seed_reliability.py's JSON files ('' leaves the section out)"
        )
    files = []
    for path in Path(folder).glob("*_*.json"):
        day, device = path.stem.split("_", 1)
        if not (len(day) == 8 and day.isdigit()):
            continue
        record = json.loads(path.read_text())
        files.append(
            ResultFile(
                path=path,
                device=device,
                day=f"{day[:4]}-{day[4:6]}-{day[6:]}",
                machine=_machine(record),
                rows=list(record.get("rows") or []),
            )
        )
    files.sort(key=lambda f: f.day, reverse=True)
    return sorted(files, key=lambda f: (not f.device.startswith("cpu"), f.device))


@functools.cache
def _composed(overrides: tuple[str, ...]) -> RunConfig:
    return compose_run_config(list(overrides))


def learned_part(config: RunConfig) -> dict[str, Any]:
    """`config` as a dict without `NOT_LEARNED_FIELDS`: what two rows must share to compare."""
    values = dataclasses.asdict(config)
    return {key: value for key, value in values.items() if key not in NOT_LEARNED_FIELDS}


def recorded_config(config: RunConfig) -> dict[str, Any]:
    """`learned_part(config)` with dotted keys and JSON values (`agent.tau`, `env.goals`): what a
    seed-reliability row records as its `config`, so that a default changed after the row ran is
    seen even where its overrides still compose to today's defaults."""
    flat: dict[str, Any] = {}

    def walk(prefix: str, values: Mapping[str, Any]) -> None:
        for key, value in values.items():
            if isinstance(value, Mapping):
                walk(f"{prefix}{key}.", value)
            else:
                flat[f"{prefix}{key}"] = json.loads(json.dumps(value))

    walk("", learned_part(config))
    return flat


BEHAVIOUR_BEFORE_ADDED_FIELDS = {"best_actor_by": "return"}
"""Fields added to the config after rows began to record theirs, whose default is not always the
behaviour from before them: a recorded config without the key ran with this value."""


def config_mismatch(recorded: Mapping[str, Any], config: RunConfig) -> str | None:
    """The keys whose value `recorded` (a row's `config`) and `config` disagree on, in words, or
    None. Keys only one side has are not compared: a field added since keeps old behaviour at its
    default (except those of BEHAVIOUR_BEFORE_ADDED_FIELDS, compared at their old behaviour), and
    one removed no longer exists to differ."""
    recorded = {**BEHAVIOUR_BEFORE_ADDED_FIELDS, **recorded}
    today = recorded_config(config)
    changed = sorted(key for key in recorded.keys() & today.keys() if recorded[key] != today[key])
    if not changed:
        return None
    shown = ", ".join(f"{key}={recorded[key]} (today {today[key]})" for key in changed[:3])
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    return f"ran with {shown}{more}: a default changed since"


def default_configs(experiment: str, physics: str) -> dict[str, RunConfig]:
    """{variant: config} of `experiment` now: its defaults with `physics`, and HER off beside
    them where the defaults relabel with HER."""
    config = _composed((f"experiment={experiment}", f"env.physics={physics}"))
    variants = {DEFAULTS: config}
    if config.her_relabel_prob > 0:
        variants[WITHOUT_HER] = replace(config, her_relabel_prob=0.0)
    return variants


def last_evaluation_transitions(config: RunConfig) -> int:
    """Transitions per seed at the last periodic evaluation of `config` (make_train's schedule:
    whole blocks of evaluation intervals): the row's `total_transitions` under this config."""
    per_iteration = config.num_envs * config.env_steps_per_iteration
    interval, evaluations = in_graph_schedule(config, per_iteration)
    return interval * evaluations * per_iteration


def recorded_mismatch(row: Mapping[str, Any], config: RunConfig) -> str | None:
    """Why what `row` recorded of its run does not fit `config`, or None where it fits (a fact
    the row did not record is not checked, except the transitions, which every row has)."""
    # Set by hand on a row that no longer stands for its overrides: its code was reverted, or a
    # default changed before rows recorded their config.
    if row.get("superseded"):
        return f"superseded: {row['superseded']}"
    if row.get("config"):  # rows written since the benchmark records its whole config
        mismatch = config_mismatch(row["config"], config)
        if mismatch:
            return mismatch
    expected, recorded = last_evaluation_transitions(config), row.get("total_transitions")
    if recorded != expected:
        shown = f"{recorded:,}" if isinstance(recorded, int) else "an unrecorded number of"
        return (
            f"last evaluation at {shown} transitions, today's {expected:,} (another budget or "
            "evaluation grid)"
        )
    if row.get("solved_success") not in (None, config.solved_success):
        return f"solved at {row['solved_success']}, today's solved_success {config.solved_success}"
    if row.get("test_episodes") not in (None, config.final_eval_episodes):
        return f"{row['test_episodes']} test episodes, today's {config.final_eval_episodes}"
    return None


def classify(row: Mapping[str, Any]) -> tuple[str | None, RunConfig | None, str | None]:
    """(variant, its config, None) for a row at its experiment's current defaults; (None, config,
    reason) for one whose overrides compose to them but whose record does not fit; (None, None,
    None) for a row of another configuration or of an experiment that no longer exists."""
    experiment, physics = row.get("experiment"), row.get("physics")
    if experiment not in EXPERIMENTS or not physics or not row.get("seeds"):
        return None, None, None
    if len(row.get("success_per_seed") or ()) != len(row["seeds"]):
        return None, None, None  # no per-seed successes to compute the numbers from
    try:
        overrides = shlex.split(row.get("overrides") or "")
        composed = _composed((f"experiment={experiment}", *overrides))
        variants = default_configs(experiment, physics)
    except ConfigError:  # a key or value the config no longer has: not today's defaults
        return None, None, None
    for variant, config in variants.items():
        if learned_part(composed) == learned_part(config):
            reason = recorded_mismatch(row, config)
            return (None, config, reason) if reason else (variant, config, None)
    return None, None, None


def actor_numbers(row: Mapping[str, Any], prefix: str, solved_success: float) -> dict[str, Any]:
    """One actor's numbers over the row's seeds (`prefix` '' for the best actor, 'final_' for
    the final one): success (mean, 95% CI), seeds solved, battery over the solving seeds, and the
    goals each seed never reached (multi-goal rows)."""
    seeds = [str(s) for s in row["seeds"]]
    success = dict(zip(seeds, row[f"{prefix}success_per_seed"]))
    battery = dict(zip(seeds, row.get(f"{prefix}battery_per_seed") or [None] * len(seeds)))
    solved = [s for s in seeds if success[s] is not None and success[s] >= solved_success]
    per_goal = row.get(f"{prefix}success_per_goal")
    never = (
        {
            seed: [goal for goal, value in zip(row["goals"], values) if value == 0.0]
            for seed, values in zip(seeds, per_goal)
        }
        if per_goal and row.get("goals")
        else {}
    )
    return {
        "success": seed_statistic(success),
        "solved": len(solved),
        "num_seeds": len(seeds),
        "battery_solved": seed_statistic({s: battery[s] for s in solved}),
        "goals_never_reached": {seed: goals for seed, goals in never.items() if goals},
    }


def select_rows(folder: str | Path) -> dict[str, Any]:
    """{'experiments': names with a row in `folder` or in the paper, 'shown': [ShownRow],
    'left_out': [LeftOut]}: for every experiment, device and variant the rows at the current
    defaults of the newest file holding one; the rows that compose to the defaults but whose
    record does not fit, counted by file and reason."""
    files = read_result_files(folder)
    shown: list[ShownRow] = []
    counts: dict[tuple[str, Path, str], int] = {}
    taken: dict[tuple[str, str, str], str] = {}  # (experiment, device, variant): the file's day
    for source in files:  # newest first per device
        for row in source.rows:
            variant, config, reason = classify(row)
            if reason:
                key = (row["experiment"], source.path, reason)
                counts[key] = counts.get(key, 0) + 1
            if variant is None or config is None:
                continue
            slot = (row["experiment"], source.device, variant)
            if taken.setdefault(slot, source.day) != source.day:
                continue  # a newer file of this device has this experiment's variant
            has_final = len(row.get("final_success_per_seed") or ()) == len(row["seeds"])
            shown.append(
                ShownRow(
                    experiment=row["experiment"],
                    variant=variant,
                    source=source,
                    row=row,
                    best=actor_numbers(row, "", config.solved_success),
                    final=actor_numbers(row, "final_", config.solved_success)
                    if has_final
                    else None,
                )
            )
    by_path = {f.path: f for f in files}
    left_out = [
        LeftOut(experiment, by_path[path], reason, count)
        for (experiment, path, reason), count in counts.items()
    ]
    present = {r.get("experiment") for f in files for r in f.rows}
    names = [n for n in EXPERIMENTS if n in present or n in PAPER["experiments"]]
    order = {name: index for index, name in enumerate(names)}
    shown.sort(key=lambda s: (order.get(s.experiment, len(order)), s.variant != DEFAULTS))
    left_out.sort(key=lambda item: order.get(item.experiment, len(order)))
    return {"experiments": names, "shown": shown, "left_out": left_out}


def seeds_text(seeds: Sequence[int]) -> str:
    """'0-4' for consecutive seeds, else '0, 2, 5'."""
    seeds = list(seeds)
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))
