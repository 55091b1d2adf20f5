"""Provenance of a sweep (``meta.json``): what ran, with what, where and when."""

from __future__ import annotations

import datetime
import importlib.metadata
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

from archie_sim import __version__

PACKAGES = (
    "archie-sim",
    "numpy",
    "pybullet",
    "pandas",
    "matplotlib",
    "pyyaml",
    "pillow",
    "tqdm",
    "shapely",
    "ompl",
    "dask",
    "distributed",
)


def now() -> str:
    """The local time with its offset, ISO 8601, to the second."""
    return datetime.datetime.now().astimezone().isoformat(timespec="seconds")


def package_versions() -> dict[str, str | None]:
    versions: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def git_commit(package: Path | None = None) -> dict[str, object] | None:
    """The commit of the git checkout whose tracked files archie_sim runs from, and whether
    tracked files differ from it. None when the package directory (default: archie_sim's own)
    is not tracked by a git work tree: an installed copy, even one in a virtual environment
    inside a checkout, whose code need not match the checkout's; also None without git."""
    package = (package or Path(__file__).resolve().parents[1]).resolve()
    where = package.parent
    try:
        tracked = subprocess.run(
            ["git", "ls-files", "--error-unmatch", "--", package.name], cwd=where, capture_output=True, timeout=10
        )
        if tracked.returncode != 0:
            return None
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, timeout=10)
        if commit.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit.stdout.strip(), "dirty": bool(dirty.stdout.strip())}


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def collect(argv: list[str] | None = None, **extra) -> dict:
    """The provenance record; `extra` (planners, seeds, scenario count, ...) is merged in."""
    record = {
        "command": ["archie-sim", *(sys.argv[1:] if argv is None else argv)],
        "cwd": os.getcwd(),
        "archie_sim_version": __version__,
        "git": git_commit(),
        "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(),
        "packages": package_versions(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "hostname": platform.node(),
        "started": now(),
        "finished": None,
    }
    record.update(extra)
    return record


def write(path: Path, record: dict) -> None:
    tmp = Path(str(path) + ".tmp")
    tmp.write_text(json.dumps(record, indent=2, sort_keys=False, default=str) + "\n")
    os.replace(tmp, path)


def read(path: Path) -> dict | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError):
        return None
