"""benchmarks/compile_programs.py: its unrolled Threefry hash gives jax's bits."""

import json
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
from jax.extend.random import threefry2x32_p

from quadnav_jax.runtime import unrolled_threefry


def test_unrolled_threefry_matches_the_known_answers_and_jax():
    # Random123's known-answer vectors for Threefry-2x32 with 20 rounds.
    for key, count, expected in (
        ((0, 0), (0, 0), (0x6B200159, 0x99BA4EFE)),
        ((0xFFFFFFFF,) * 2, (0xFFFFFFFF,) * 2, (0x1CB996FC, 0xBB002BE7)),
        ((0x13198A2E, 0x03707344), (0x243F6A88, 0x85A308D3), (0xC4923A9C, 0x483DF7A0)),
    ):
        with np.errstate(over="ignore"):
            got = unrolled_threefry(*(np.uint32(v) for v in key + count))
        assert tuple(int(v) for v in got) == expected
    rng = np.random.default_rng(0)
    k1, k2 = (np.uint32(v) for v in rng.integers(0, 2**32, 2))
    x1, x2 = (rng.integers(0, 2**32, 1000).astype(np.uint32) for _ in range(2))
    reference = jax.jit(lambda *a: threefry2x32_p.bind(*a))(k1, k2, x1, x2)  # jax's lowering
    with np.errstate(over="ignore"):
        ours = unrolled_threefry(k1, k2, x1, x2)
    assert all(np.array_equal(np.asarray(r), o) for r, o in zip(reference, ours, strict=True))


_COUNT_DRAWS = """
import json, sys
import jax
from benchmarks.compile_programs import sizes
from quadnav_jax import runtime
if sys.argv[1] == "unrolled":
    runtime.unroll_threefry_on_cpu()
def draws(key):
    a, b = jax.random.split(key)
    return jax.random.normal(a, (3,)), jax.random.uniform(b, (5, 2))
lowered = jax.jit(draws).lower(jax.random.PRNGKey(0))
print(json.dumps(sizes(lowered.as_text(), lowered.compile().as_text())))
"""


def _count_draws(lowering: str) -> dict:
    """sizes() of a program of one split and two draws, in a fresh process: the lowering of the
    hash is process-wide (train.main unrolls it), so another test's call must not decide it."""
    out = subprocess.run(
        [sys.executable, "-c", _COUNT_DRAWS, lowering],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[1],
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_sizes_count_the_threefry_loops_of_a_program():
    rolled, unrolled = _count_draws("rolled"), _count_draws("unrolled")
    # One hash per distinct shape of bits: the split and the two draws; JAX's CPU lowering makes
    # each a while loop, the unrolled one none.
    assert rolled["threefry_loops"] == 3 and rolled["stablehlo_whiles"] == 3
    assert unrolled["threefry_loops"] == 3 and unrolled["stablehlo_whiles"] == 0
    assert rolled["hlo_fusions"] > 0 and unrolled["hlo_fusions"] > 0
