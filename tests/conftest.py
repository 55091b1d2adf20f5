"""Shared fixtures: paths into the repository and the seed maps."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SEED_DIR = REPO / "scenarios" / "seed"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def seed_scenarios():
    from archie_sim.scenario import load_scenarios

    return load_scenarios([SEED_DIR])
