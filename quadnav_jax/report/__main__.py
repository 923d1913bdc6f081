"""`python -m quadnav_jax.report report.runs=DIR key=value ...`: write the tables and figures.

python -m quadnav_jax.report report.runs=runs report.out=results/report
python -m quadnav_jax.report report.runs=runs report.results_md=RESULTS.md
python -m quadnav_jax.report report.results_md=RESULTS.md   # only its seed-reliability section
"""

from __future__ import annotations

import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from quadnav_jax.cli import check_output_paths, parse_command_line, run_main
from quadnav_jax.config import ConfigError
from quadnav_jax.report.reliability_markdown import splice_reliability_section
from quadnav_jax.report.results import TABLE_FILE, build_report
from quadnav_jax.runtime import configure_xla

PROG = "quadnav_jax.report"
KEYS = ("report",)
"""The keys its --help lists."""


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Compose the config from `argv` (hydra overrides), build the report, print what it wrote."""
    configure_xla()  # before the backend starts: XLA reads its flags then
    argv = list(sys.argv[1:] if argv is None else argv)
    config = parse_command_line(argv, PROG, __doc__, KEYS)
    options = config.report
    if not options.runs and options.results_md and options.reliability:
        # The seed-reliability rows are committed JSON: no run folder is needed for them.
        path = splice_reliability_section(options.results_md, options.reliability)
        print(f"wrote {path}'s seed-reliability section from {options.reliability}")
        return {"results_md": str(path), "reliability": options.reliability}
    if not options.runs:
        raise ConfigError(
            "report.runs=DIR is required: the folder holding the training run folders "
            "(or report.results_md=FILE alone: only its seed-reliability section)"
        )
    if not Path(options.runs).is_dir():  # a missing input: FileNotFoundError, as build_report's
        raise FileNotFoundError(
            f"report.runs={options.runs!r} is not a folder: give the folder "
            "holding the training runs"
        )
    check_output_paths(config, folders={"report.out": options.out})
    command = "python -m quadnav_jax.report " + shlex.join(argv)
    results = build_report(
        options.runs,
        options.out,
        options.extras,
        command=command,
        figures=options.figures,
        results_md=options.results_md or None,
        reliability=options.reliability or None,
    )
    done = [n for n, e in results["experiments"].items() if e.get("status") == "ok"]
    out = Path(options.out)
    written = [out / name for name in (TABLE_FILE, "results.json") if (out / name).is_file()]
    written += [Path(options.results_md)] if options.results_md else []
    print(
        f"{len(done)} experiment(s) with runs ({', '.join(done) or 'none'}); "
        f"wrote {', '.join(map(str, written))} and {len(results['figures'])} figure(s)"
    )
    for warning in results["warnings"]:
        print(f"warning: {warning}")
    return results


if __name__ == "__main__":
    run_main(main)
