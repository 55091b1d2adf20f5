"""archie-sim: scenarios, PyBullet execution, checks, sweeps, reports and the CLI.

The planners themselves live in the numpy-only package `planner`. As a library::

    import archie_sim
    outcome = archie_sim.plan("scenarios/seed/fig93.yaml", planner="bintree")
    print(outcome.plan.status, outcome.result.ratio)

`load_scenario`, `plan`, `simulate` and `read_results` are defined in `archie_sim.api` and
loaded on first use, so ``import archie_sim`` stays light (no pybullet, matplotlib or pandas).
The sweep function is `archie_sim.api.sweep` (``archie_sim.sweep`` is the subpackage of the
sweep machinery).
"""

__version__ = "0.1.0"

__all__ = ["__version__", "load_scenario", "plan", "read_results", "simulate"]

_API = ("load_scenario", "plan", "read_results", "simulate")


def __getattr__(name: str):
    if name in _API:
        from archie_sim import api

        value = getattr(api, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'archie_sim' has no attribute '{name}'")


def __dir__():
    return sorted(set(globals()) | set(__all__))
