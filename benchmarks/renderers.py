"""BENCHMARKS.md's table of each script: its JSON rows to Markdown blocks (benchmarks/tables.py).

One function per script, each the counterpart of the table the script prints; a script without
one gets `plain_table`. No JAX: these read JSON rows only.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable

from benchmarks import l2f_training
from benchmarks.formatting import format_rate, markdown_table
from benchmarks.seed_reliability_table import render_seed_reliability


def _num(value, digits: int = 1, scale: float = 1.0) -> str:
    return "-" if value is None else f"{value * scale:.{digits}f}"


def plain_table(rows: list[dict]) -> list[str]:
    """The rows' scalar fields as columns (no lists or dicts), for rows without a renderer."""
    columns = list(
        dict.fromkeys(k for r in rows for k, v in r.items() if not isinstance(v, (dict, list)))
    )

    def cell(value) -> str:
        return "-" if value is None else f"{value:.4g}" if isinstance(value, float) else str(value)

    return [markdown_table(columns, [[cell(r.get(c)) for c in columns] for r in rows])]


def _env_throughput(rows: list[dict]) -> list[str]:
    def cells(row: dict) -> list:
        bare, env = row.get("bare"), row.get("env")
        bare_rate = bare.get("rate") if isinstance(bare, dict) else None
        env_rate = env.get("rate") if isinstance(env, dict) else None
        substep_rate = env_rate * row["substeps"] if env_rate else None

        def pair(key: str, digits: int) -> str:
            return ", ".join(
                _num(v.get(key) if isinstance(v, dict) else None, digits) for v in (bare, env)
            )

        return [
            row["backend"],
            row["batch"],
            format_rate(bare_rate) if bare_rate else str(bare),
            format_rate(env_rate) if env_rate else str(env),
            format_rate(substep_rate),
            f"{substep_rate / bare_rate:.2f}" if bare_rate and substep_rate else "-",
            pair("compile_s", 1),
            pair("cpu_over_wall", 2),
        ]

    rows = sorted(rows, key=lambda r: (r["batch"], r["backend"]))
    return [
        markdown_table(
            [
                "backend",
                "batch",
                "bare steps/s",
                "env steps/s",
                "env substeps/s",
                "env/bare",
                "compile s (bare, env)",
                "cpu/wall (bare, env)",
            ],
            [cells(r) for r in rows],
        )
    ]


PHYSICS_RATIOS = [
    ("rigid step", "cf fp rotor_vel"),
    ("rigid step", "cf so_rpy attitude"),
    ("rigid+ctrl", "cf fp attitude"),
    ("env (rigid)", "cf gym ReachPos"),
    ("mjx step", "cf fp rotor_vel"),
]


def _physics_throughput(rows: list[dict]) -> list[str]:
    cases = list(dict.fromkeys(r["case"] for r in rows))
    batches = sorted({r["batch"] for r in rows})
    value = {(r["case"], r["batch"]): r.get("steps_per_s") for r in rows}
    shown = {
        (r["case"], r["batch"]): format_rate(r["steps_per_s"])
        if r.get("steps_per_s") is not None
        else r.get("status", "-")
        for r in rows
    }
    tables = [
        markdown_table(
            ["batch"] + cases, [[b] + [shown.get((c, b), "-") for c in cases] for b in batches]
        )
    ]
    pairs = [(a, b) for a, b in PHYSICS_RATIOS if a in cases and b in cases]
    if pairs:

        def ratio(a: str, b: str, n: int) -> str:
            ours, theirs = value.get((a, n)), value.get((b, n))
            return f"{ours / theirs:.3g}x" if ours and theirs else "-"

        tables.append(
            "Ratios (ours / crazyflow; > 1: ours faster):\n\n"
            + markdown_table(
                ["batch"] + [f"{a} / {b}" for a, b in pairs],
                [[n] + [ratio(a, b, n) for a, b in pairs] for n in batches],
            )
        )
    return tables


def _env_step_breakdown(rows: list[dict]) -> list[str]:
    table, previous, bare = [], {}, {}
    for row in rows:
        batch, ms = row["batch"], row["ms_per_control_step"]
        stacked = row.get("stacked", True)
        increment = f"{ms - previous[batch]:+.2f}" if stacked and batch in previous else ""
        bare.setdefault(batch, ms)
        table.append(
            [batch, row["layer"], f"{ms:.3f}", increment, _num(row.get("cpu_over_wall"), 2)]
        )
        if stacked:
            previous[batch] = ms
    table += [[b, "env / bare (rate)", f"{bare[b] / previous[b]:.2f}", "", ""] for b in bare]
    return [
        markdown_table(
            ["batch", "layer", "ms per control step", "over the layer above", "cpu/wall"], table
        )
        + "\n\n(the increment of 6 is over 4: the reset and the select where done)"
    ]


def _mjx_cpu_scaling(rows: list[dict]) -> list[str]:
    def us(seconds, row, steps=1):
        return "-" if seconds is None else f"{seconds / steps / row['batch'] * 1e6:.2f}"

    table = [
        [
            r["batch"],
            _num(r["compile_s"]),
            _num(r["working_set_bytes"], 1, 1e-6),
            _num(r["working_set_bytes"] / r["batch"], 1, 1e-3),
            _num(r["step_wall_median_s"], 1, 1e3),
            us(r["step_wall_median_s"], r),
            us(r["step_cpu_median_s"], r),
            us(r["loop_wall_s"], r, r["loop_steps"]),
            us(r["loop_cpu_s"], r, r["loop_steps"]),
            us(r.get("chunked_loop_cpu_s"), r, r["loop_steps"]),
        ]
        for r in rows
    ]
    return [
        markdown_table(
            [
                "batch",
                "compile s",
                "working set MB",
                "kB/env",
                "step wall ms",
                "us/env wall",
                "us/env CPU",
                "loop us/env wall",
                "loop us/env CPU",
                "chunked loop us/env CPU",
            ],
            table,
        )
    ]


def _train_time_to_solve(rows: list[dict]) -> list[str]:
    breakdown = (
        "startup_s",
        "setup_s",
        "first_iteration_s",
        "eval_seconds",
        "checkpoint_seconds",
        "train_seconds",
    )
    work = ("tracing_s", "lowering_s", "xla_compile_s", "cache_load_s")
    table = []
    # L2F's training (timed in the same call) has a table of its own, and the ratio of our median
    # time to solve to its median; rows of anything else (the L2F simulator, ...) a plain table.
    l2f = l2f_training.training_rows(rows)
    others = [r for r in rows if ("cache" not in r or "overrides" not in r) and r not in l2f]
    for r in rows:
        if r in others or r in l2f:
            continue
        name = f"`{r['overrides']}`" if r["overrides"] else "(defaults, MJX)"
        if r.get("code", "checkout") != "checkout":  # a baseline revision timed in the same run
            name += f" at `{r['code']}`"
        if "error" in r:
            table.append([name, r["cache"], f"FAILED rc={r['returncode']}"] + [""] * 8)
            continue
        solve = (
            _num(r.get("time_to_solve_s"))
            if r.get("status") == "solved"
            else f"not solved ({r.get('status')})"
        )
        compile_work = r.get("compile_work_s") or {}
        table.append(
            [
                name,
                r["cache"],
                solve,
                _num(r["process_wall_s"]),
                " + ".join(_num(r.get(k)) for k in breakdown),
                f"{r['transitions']:,}",
                f"{r['env_steps_per_s']:,.0f}",
                f"{r['updates_per_s']:,.0f}",
                f"{r['final_success']:.0%}",
                f"{_num(r['final_battery'])} ({_num(r.get('battery_ratio_to_straight_line'), 3)})",
                " + ".join(_num(compile_work.get(k)) for k in work),
            ]
        )
    return (
        [
            markdown_table(
                [
                    "run",
                    "cache",
                    "time to solve (s)",
                    "process wall (s)",
                    "startup + setup + 1st iteration + evals + checkpoints + training (s)",
                    "transitions",
                    "env steps/s",
                    "updates/s",
                    "final success (100 ep.)",
                    "battery (/ straight line)",
                    "compile work: tracing + lowering + XLA + cache loads (s)",
                ],
                table,
            )
        ]
        + (_l2f_training(rows, l2f) if l2f else [])
        + (plain_table(others) if others else [])
    )


def _l2f_training(rows: list[dict], l2f: list[dict]) -> list[str]:
    """L2F's training runs of the call, and each of our configurations' median time to solve
    (this checkout's code, cold cache) over L2F's median training time."""
    first = l2f[0]
    text = (
        f"Learning to Fly's own TD3 training in the same call (300k steps, fixed budget; "
        f"learning-to-fly `{(first.get('l2f_commit') or '?')[:7]}`, RLtools "
        f"`{(first.get('rl_tools_commit') or '?')[:7]}`, {first['backend']}, "
        f"{first.get('compiler')}, `{first.get('flags')}`; its compile "
        f"{_num(first['compile_s'])} s, not counted):"
    )
    table = [[r["repeat"], _num(r["training_s"]), _num(r["process_wall_s"])] for r in l2f]
    reference = l2f_training.median_training_s(l2f)
    ratios = []
    for overrides in dict.fromkeys(r["overrides"] for r in rows if "overrides" in r):
        solved = [
            r["time_to_solve_s"]
            for r in rows
            if r.get("overrides") == overrides
            and r.get("code", "checkout") == "checkout"
            and r.get("cache") == "cold"
            and r.get("status") == "solved"
        ]
        if solved:
            name = f"`{overrides}`" if overrides else "(defaults, MJX)"
            median = statistics.median_high(solved)
            ratios.append(f"{name} {_num(median)} s, {median / reference:.2f}")
    closing = (
        f"Median time to solve (cold) / L2F's median training ({_num(reference)} s): "
        + "; ".join(ratios)
        + "."
    )
    return [
        text,
        markdown_table(["repeat", "training (s)", "process wall (s)"], table),
        closing,
    ]


def _profile_iteration(rows: list[dict]) -> list[str]:
    ceilings = next(r for r in rows if r["table"] == "ceilings")
    flops, stream = ceilings["matmul_flops_per_s"], ceilings["stream_bytes_per_s"]
    text = (
        f"Ceilings measured in the same run: f32 matmul {flops / 1e12:.2f} TFLOP/s, stream "
        f"{stream / 1e9:,.0f} GB/s (ridge {flops / stream:.0f} FLOP/byte)."
    )
    pieces = [
        [
            f"`{r['overrides']}`" if r["overrides"] else "(defaults, MJX)",
            r["piece"],
            f"{r['seconds'] * 1e3:.3g} ms",
            _num(r["flops"], 1, 1e-6),
            _num(r["bytes"], 1, 1e-6),
            f"{r['flops'] / max(r['bytes'], 1):.2f}",
            f"{100 * r['flops_per_s'] / flops:.2f}%",
            f"{100 * r['bytes_per_s'] / stream:.2f}%",
        ]
        for r in rows
        if r["table"] == "pieces"
    ]
    memory = [r for r in rows if r["table"] == "memory"]
    buffers = sorted({r["buffer_size"] for r in memory})
    largest = max(memory, key=lambda r: r["buffer_size"])  # the first: the fewest envs
    total = {(r["num_envs"], r["buffer_size"]): r["total_bytes"] for r in memory}
    grid = [
        [f"{r['num_envs']:,}", _num(r["env_bytes"], 1, 1e-6), _num(r["learner_bytes"], 2, 1e-6)]
        + [_num(total.get((r["num_envs"], b)), 1, 1e-6) for b in buffers]
        for r in memory
        if r["buffer_size"] == buffers[0]
    ]
    return [
        text,
        markdown_table(
            [
                "configuration",
                "piece",
                "time",
                "MFLOP",
                "MB accessed",
                "FLOP/byte",
                "of matmul ceiling",
                "of stream",
            ],
            pieces,
        ),
        "Memory of the training state from shapes (the first configuration; replay: "
        f"{largest['buffer_bytes'] / largest['buffer_size']:.0f} bytes per transition):\n\n"
        + markdown_table(
            ["envs", "env states MB", "learner MB"]
            + [f"total MB, {b:,}-transition buffer" for b in buffers],
            grid,
        ),
    ]


def _twin_critic_matmul(rows: list[dict]) -> list[str]:
    return [
        markdown_table(
            ["batch", "two stacks ms/grad", "stacked (vmap) ms/grad", "speed-up"],
            [
                [
                    r["batch"],
                    f"{r['two_stacks_s_per_grad'] * 1e3:.3f}",
                    f"{r['stacked_s_per_grad'] * 1e3:.3f}",
                    f"{r['speed_up']:.2f}",
                ]
                for r in rows
            ],
        )
    ]


# Script -> renderer, in the document's order (BENCHMARKS.md, "Adding a benchmark"); a script
# without one gets plain_table, after these.
RENDERERS: dict[str, Callable[[list[dict]], list[str]]] = {
    "env_throughput": _env_throughput,
    "physics_throughput": _physics_throughput,
    "env_step_breakdown": _env_step_breakdown,
    "mjx_cpu_scaling": _mjx_cpu_scaling,
    "train_time_to_solve": _train_time_to_solve,
    "seed_reliability": render_seed_reliability,
    "profile_iteration": _profile_iteration,
    "twin_critic_matmul": _twin_critic_matmul,
}
