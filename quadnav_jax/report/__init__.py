"""`python -m quadnav_jax.report report.runs=DIR [report.out=results]`: the paper's table and figures, rebuilt.

Reads the run folders under `report.runs` that `python -m quadnav_jax.train` wrote (one folder per
seed: a config.json beside a final_eval.json; `num_seeds > 1` runs hold one seed<N>/ folder each),
groups them by experiment (`name` in config.json) and seed (`seed`), and writes into `report.out`:

  * results_table.md: the paper's results (docs/task.md, "The paper's results") beside ours, then
    one table per experiment with every controller of its final evaluation (without any run: a
    line saying so, and no file at all where the energy section goes to `report.results_md`);
  * results.json: the same numbers, per seed and aggregated, with the files they came from;
  * the figures as PNG: test curves (Fig. 2; multi-goal: Fig. 7), trajectories (Figs. 3-4),
    battery with vs without the constraint (Fig. 5), agents vs PID1 and PID2 (Fig. 6);
  * with `report.results_md=RESULTS.md`, that file's marked sections: the energy study's and the
    seed-reliability one (every experiment's rows at its current defaults, from the JSON of
    benchmarks/seed_reliability.py in `report.reliability`; `report.results_md` without
    `report.runs` writes only this one, which needs no run folder).

The command line is `key=value` overrides of the one config tree (`quadnav_jax.cli`); the
report's keys are the `report.` block (`config.ReportConfig`: runs, out, extras, figures,
results_md, reliability).

Aggregation: a number of the agent is first computed per seed on that seed's final evaluation
(identical episodes for every controller), then averaged over seeds with a 95% percentile
bootstrap interval (evaluation.metrics.bootstrap_ci). With a single seed the interval of a
success rate is the Wilson interval over its episodes, and battery numbers have none. Battery
used averages successful episodes only (evaluation.metrics). Battery ratios between two
controllers are paired: the means over the episodes that BOTH reached the goal, read from the
trajectories file (the summary means over each one's own successes when that file is missing).
Experiments without runs are reported as "not run"; nothing here runs a simulation.

Modules, one job each: `paper` (the paper's numbers, `paper_results.yaml`, and the experiment
list, read from the experiment configs), `runs` (finding runs), `stats` (statistics over seeds),
`extras` (the differentiable tools' files), `tables` (Markdown), `figures` (PNG), `results`
(results.json and the whole report), `__main__` (the command line); the energy study of
docs/energy.md (`report.extras`/energy, written by benchmarks/energy_study.sh): `energy` (its
numbers), `energy_markdown` (its section, also spliced into `report.results_md`) and
`energy_figures` (power against speed, speed profiles); the seed-reliability rows:
`reliability` (which rows are the current defaults, their numbers over seeds) and
`reliability_markdown` (their section of `report.results_md`).
"""

from quadnav_jax.report.formatting import format_statistic
from quadnav_jax.report.paper import EXPERIMENTS, MULTI_GOAL_EXPERIMENTS, PAPER
from quadnav_jax.report.results import build_report, build_results
from quadnav_jax.report.runs import CONFIG, FINAL_EVAL, SeedRun, discover_runs, find_files
from quadnav_jax.report.stats import paired_battery_ratio, seed_statistic
from quadnav_jax.report.tables import format_markdown, paper_rows

__all__ = [
    "CONFIG",
    "EXPERIMENTS",
    "FINAL_EVAL",
    "MULTI_GOAL_EXPERIMENTS",
    "PAPER",
    "SeedRun",
    "build_report",
    "build_results",
    "discover_runs",
    "find_files",
    "format_markdown",
    "format_statistic",
    "paired_battery_ratio",
    "paper_rows",
    "seed_statistic",
]
