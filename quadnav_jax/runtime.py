"""Process-wide settings that entry points apply before JAX starts; importing the package sets none.

A library user who wants the same CPU speed calls `configure_xla()` once, before the first JAX
computation (XLA reads its flags when the backend starts, not when `jax` is imported), and
`unroll_threefry_on_cpu()` before the first jit (it changes how later programs are lowered).
"""

from __future__ import annotations

import os

import numpy as np

# On jaxlib 0.10's CPU backend, XLA's YNNPACK reduce fusions cost 20-100x more per env above ~2k
# envs and halve MJX's speed at any batch (BENCHMARKS.md, "CPU flags"); this switches them off.
CPU_FUSION_FLAG = "--xla_cpu_experimental_ynn_fusion_type="


def configure_xla() -> bool:
    """Add the CPU fusion flag to XLA_FLAGS on jaxlib 0.10.x (where it is known to exist) unless
    the user already set one; returns whether XLA_FLAGS was changed."""
    try:
        from importlib.metadata import version

        jaxlib_version = version("jaxlib")
    except Exception:  # noqa: BLE001 - no jaxlib metadata: leave XLA alone
        return False
    flags = os.environ.get("XLA_FLAGS", "")
    if not jaxlib_version.startswith("0.10.") or "ynn_fusion_type" in flags:
        return False
    os.environ["XLA_FLAGS"] = (flags + " " + CPU_FUSION_FLAG).strip()
    return True


def skip_mujoco_rendering() -> bool:
    """For a process that never renders (a training run; call before `import mujoco`): set
    MUJOCO_GL=disable unless the user set it, so the import skips loading its OpenGL backend
    (glfw through cffi, ~0.06 s of CPU); returns whether it was set."""
    if "MUJOCO_GL" in os.environ:
        return False
    os.environ["MUJOCO_GL"] = "disable"
    return True


# XLA's CPU compile of a program that runs once (or briefly) can cost more than its run. Without
# the CPU fusion emitters the rigid goal-A training init compiles in 3.8-4.5 s of CPU instead of
# 4.4-6.0 s, with bit-identical results (tests/training/test_fast_compile.py); its evaluation
# would compile in 2.6-3.1 s instead of 3.5-5.0 s (2-core CPU, 2026-12-16), but a trained actor's
# returns then differ in their last bit, so the driver compiles it with the defaults. LLVM -O0
# (xla_backend_optimization_level=0) would cut both to under 1 s, but it changes the init's
# floats in their last bit, and with them a seed's whole training run; the training block keeps
# the emitters: without them it runs ~15% slower.
FAST_COMPILE_CPU_OPTIONS = {"xla_cpu_use_fusion_emitters": False}


def fast_compile_options(platform: str) -> dict[str, object]:
    """XLA compile options for programs whose compile outlasts their run on `platform` (pass to
    `jax.jit(f).lower(...).compile(...)`): `FAST_COMPILE_CPU_OPTIONS` on a CPU while the Threefry
    hash is JAX's rolled loop, none elsewhere. With `unroll_threefry_on_cpu` XLA's defaults
    compile the init faster still (2.6 s of CPU against 3.9 s with these options and the rolled
    hash, and 3.9 s with these options and the unrolled one; 2-core CPU, loaded, 2026-12-16)."""
    return dict(FAST_COMPILE_CPU_OPTIONS) if platform == "cpu" and not _threefry_unrolled else {}


THREEFRY_ROTATIONS = ((13, 15, 26, 6), (17, 29, 16, 24))
"""Threefry-2x32's rotation constants, alternating per group of four rounds (Salmon et al. 2011)."""


def _rotate_left(value, bits: int):
    return (value << np.uint32(bits)) | (value >> np.uint32(32 - bits))


def unrolled_threefry(key1, key2, count1, count2):
    """Threefry-2x32 with 20 rounds as straight-line code (uint32 jax or numpy arrays): five
    groups of four rounds, each followed by a key injection (schedule k0, k1, k0^k1^0x1BD11BDA)."""
    schedule = (key1, key2, key1 ^ key2 ^ np.uint32(0x1BD11BDA))
    x0, x1 = count1 + schedule[0], count2 + schedule[1]
    for group in range(5):
        for bits in THREEFRY_ROTATIONS[group % 2]:
            x0 = x0 + x1
            x1 = _rotate_left(x1, bits) ^ x0
        x0 = x0 + schedule[(group + 1) % 3]
        x1 = x1 + schedule[(group + 2) % 3] + np.uint32(group + 1)
    return x0, x1


def unroll_threefry_on_cpu() -> None:
    """Lower JAX's Threefry hash (every jax.random draw) on the CPU as `unrolled_threefry`: the
    same bits, without the rolled 5-iteration loop JAX emits there. Each draw of a new shape is
    a loop of its own (20 in the training block), each a while with its own kernels and copies;
    straight-line, XLA fuses the hash with its consumers (BENCHMARKS.md "Findings")."""
    # Start-up time: jax loads only when an entry point asks for this, not with runtime.
    from jax.extend.random import threefry2x32_p
    from jax.interpreters import mlir

    global _threefry_unrolled
    mlir.register_lowering(
        threefry2x32_p,
        mlir.lower_fun(unrolled_threefry, multiple_results=True),
        platform="cpu",
    )
    _threefry_unrolled = True


_threefry_unrolled = False


def threefry_unrolled() -> bool:
    """Whether this process lowers the Threefry hash with `unroll_threefry_on_cpu`."""
    return _threefry_unrolled
