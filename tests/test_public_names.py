"""Every module's `__all__` names what the module defines, once each."""

import importlib
import pkgutil

import pytest

import archie_sim
import planner


def _modules():
    for package in (archie_sim, planner):
        yield package.__name__
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            if not info.name.endswith(".__main__"):  # runs the command line on import
                yield info.name


OPTIONAL = {"planner.peers.ompl_planners"}  # needs the `ompl` extra


@pytest.mark.parametrize("name", sorted(set(_modules())))
def test_all_names_exist_once(name):
    if name in OPTIONAL:
        pytest.importorskip("ompl")
    module = importlib.import_module(name)
    names = getattr(module, "__all__", None)
    if names is None:
        return
    assert len(names) == len(set(names)), f"{name}.__all__ repeats a name"
    missing = [n for n in names if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ names what it does not define: {missing}"
