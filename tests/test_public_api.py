"""Every name a package lists in ``__all__`` imports from it (``from facet_trl import *`` works)."""

import importlib

import pytest

PACKAGES = ["facet_trl", "facet_trl.envs", "facet_trl.envs.robots", "facet_trl.transforms", "facet_trl.modules",
            "facet_trl.training", "facet_trl.eval"]


@pytest.mark.parametrize("name", PACKAGES)
def test_all_names_import(name):
    package = importlib.import_module(name)
    exported = getattr(package, "__all__", None)
    assert exported, f"{name} has no __all__"
    missing = [n for n in exported if not hasattr(package, n)]
    assert not missing, f"{name}.__all__ lists names it does not define: {missing}"
