"""Process-wide settings that entry points apply before JAX starts; importing the package sets none.

A library user who wants the same CPU speed calls `configure_xla()` once, before the first JAX
computation (XLA reads its flags when the backend starts, not when `jax` is imported).
"""

from __future__ import annotations

import os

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
    `jax.jit(f).lower(...).compile(...)`): `FAST_COMPILE_CPU_OPTIONS` on a CPU, none elsewhere."""
    return dict(FAST_COMPILE_CPU_OPTIONS) if platform == "cpu" else {}
