"""Scenario files: the schema (`schema`), seeded random fields (`generate`), imports of other
benchmarks (`ompl_circles`) and the seed's maps shipped with the package (`SEED_DIR`)."""

from __future__ import annotations

from pathlib import Path

from archie_sim.scenario.schema import (
    DEFAULT_HIP_LENGTH,
    DEFAULT_MARGIN,
    SCHEMA,
    Scenario,
    dump_yaml,
    load_scenario,
    load_scenarios,
    parse_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_paths,
)

__all__ = [
    "DEFAULT_HIP_LENGTH",
    "DEFAULT_MARGIN",
    "SCHEMA",
    "Scenario",
    "dump_yaml",
    "load_scenario",
    "load_scenarios",
    "SEED_DIR",
    "parse_scenario",
    "save_scenario",
    "scenario_from_dict",
    "scenario_paths",
]

SEED_DIR = Path(__file__).resolve().parent / "seed"
"""The seed's maps (fig86a ... fig95), shipped with the package; `scenarios/seed` in a checkout
links here."""
