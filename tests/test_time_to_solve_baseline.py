"""train_time_to_solve's baseline runs import the exported revision's package, not this checkout's."""

from pathlib import Path

import pytest

from benchmarks.train_time_to_solve import revision_env


def _fake_package(root: Path, text: str) -> None:
    (root / "quadnav_jax").mkdir(parents=True)
    (root / "quadnav_jax" / "__init__.py").write_text(text)


def test_revision_env_accepts_a_tree_whose_package_wins(tmp_path):
    """A tree with its own package: a process started there with the env imports it."""
    tree = tmp_path / "code_rev"
    _fake_package(tree, "")
    env = revision_env(tree)
    assert env["PYTHONPATH"].split(":")[0] == str(tree)


def test_revision_env_refuses_a_tree_without_the_package(tmp_path):
    """A tree without the package would silently time this checkout's code (the installed one)."""
    tree = tmp_path / "code_empty"
    tree.mkdir()
    with pytest.raises(RuntimeError, match="imports quadnav_jax from"):
        revision_env(tree)
