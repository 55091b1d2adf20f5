"""archie-sim: scenarios, PyBullet execution, checks, sweeps, reports and the CLI.

The planners themselves live in the numpy-only package `planner`.
"""

__version__ = "0.1.0"
