"""Provenance of a sweep (``meta.json``): what ran, with what, where and when; the effective
value of every default a row depends on (`effective_defaults`), a SHA-256 of every input file
(`input_digests`: each scenario file, each map a scenario names and its image) and the
installed packages' versions (`package_versions`). `resume_differences` compares a folder's
record with a resumed sweep's, so that the record stays true after ``--resume``."""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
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
    """Each package of `PACKAGES` with its installed version (`importlib.metadata`; None where
    it is not installed)."""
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


# ------------------------------------------------------------------ effective defaults


def effective_defaults(simulate: bool, follower: str | None, repeats: int, time_limit: float | None) -> dict:
    """The values every run of a sweep used, defaults filled in (JSON-ready): planning (timed
    repeats, time limit and the share of it the repeats may use, the reference planner) and,
    when `simulate`, the simulation (follower mode with all its parameters, speed and turn
    rate among them; physics time step; timeout and stall rules; base drive limits; stored
    trajectory sampling). `sensor` is the sensor's parameters for a closed-loop run (None:
    open loop, no sensor model; a closed-loop mode fills it in)."""
    from archie_sim.runner import OPTIMAL
    from archie_sim.sweep.folder import TRAJECTORY_DT
    from archie_sim.sweep.worker import REPEAT_SHARE

    record: dict = {
        "planning": {
            "repeats": repeats,
            "time_limit_s": time_limit,
            "repeat_share": REPEAT_SHARE,
            "reference_planner": OPTIMAL.label,
        },
        "simulation": None,
        "sensor": None,
    }
    if simulate:
        from archie_sim.sim import simulate as sim
        from archie_sim.sim.follower import DEFAULT_FOLLOWER, follower_params
        from archie_sim.sim.scene import DEFAULT_TIMESTEP, BaseDrive

        mode = follower or DEFAULT_FOLLOWER
        record["simulation"] = {
            "follower": {"mode": mode, "params": dataclasses.asdict(follower_params(mode))},
            "timestep_s": DEFAULT_TIMESTEP,
            "timeout": {
                "factor": sim.TIMEOUT_FACTOR,
                "slack_s": sim.TIMEOUT_SLACK_S,
                "corner_allowance_s": sim.CORNER_ALLOWANCE_S,
            },
            "stall": {"s": sim.STALL_S, "move_m": sim.STALL_MOVE_M, "turn_rad": sim.STALL_TURN_RAD},
            "drive": dataclasses.asdict(BaseDrive()),
            "trajectory_dt_s": TRAJECTORY_DT,
        }
    return json.loads(json.dumps(record))  # as meta.json will read back (tuples as lists)


# ------------------------------------------------------------------ input files


def sha256_file(path) -> str:
    """The SHA-256 of a file's bytes, hex (read in blocks)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def input_digests(names, files, maps: dict[str, str] | None = None) -> dict:
    """``{"scenarios": [{name, file, sha256, map?}], "maps": [{file, sha256, image,
    image_sha256}]}``: each scenario file (`names` and `files` in load order) and each map
    YAML a scenario names (`maps`: scenario file -> the map file's path) with the image it
    names (absolute paths), each with the SHA-256 of its bytes."""
    from archie_sim.scenario.map_ref import cached_map

    maps = {file: os.path.abspath(path) for file, path in (maps or {}).items()}
    scenarios = []
    for name, file in zip(names, files):
        entry = {"name": name, "file": str(file), "sha256": sha256_file(file)}
        if file in maps:
            entry["map"] = maps[file]
        scenarios.append(entry)
    found = []
    for path in sorted(set(maps.values())):
        entry = {"file": str(path), "sha256": sha256_file(path)}
        image = cached_map(path).image
        if image:
            entry.update(image=os.path.abspath(image), image_sha256=sha256_file(image))
        found.append(entry)
    return {"scenarios": scenarios, "maps": found}


def _short(digest) -> str:
    return str(digest)[:12] if digest else "none"


def _flat(value, prefix: str = "") -> dict:
    if isinstance(value, dict):
        out = {}
        for key, inner in value.items():
            out.update(_flat(inner, f"{prefix}.{key}" if prefix else str(key)))
        return out
    return {prefix: value}


def _defaults_changes(old: dict, new: dict) -> list[dict]:
    """The effective defaults that differ (by dotted key), leaving out what an option of its
    own reports (`--repeats`, `--time-limit`, `--no-sim`, `--follower`)."""
    old, new = dict(old or {}), dict(new)
    old_sim, new_sim = old.get("simulation"), new.get("simulation")
    if (old_sim is None) != (new_sim is None):  # --no-sim differs
        old.pop("simulation", None)
        new.pop("simulation", None)
    elif old_sim and (old_sim.get("follower") or {}).get("mode") != (new_sim.get("follower") or {}).get("mode"):
        old["simulation"] = {k: v for k, v in old_sim.items() if k != "follower"}  # --follower differs
        new["simulation"] = {k: v for k, v in new_sim.items() if k != "follower"}
    old_flat, new_flat = _flat(old), _flat(new)
    changes = []
    for key in sorted(set(old_flat) | set(new_flat)):
        if key in ("planning.repeats", "planning.time_limit_s"):
            continue
        if old_flat.get(key) != new_flat.get(key):
            changes.append({"option": f"default {key}", "before": old_flat.get(key), "now": new_flat.get(key)})
    return changes


def resume_differences(previous: dict, inputs: dict, defaults: dict) -> tuple[list[dict], dict]:
    """What a resumed sweep would mix into a folder whose meta.json is `previous`: the
    scenario files (by name) and maps whose SHA-256 differs from the recorded one, and the
    effective defaults that differ, as ``{"option", "before", "now", ...}`` records (none for
    what the folder's record does not hold); and, as a second value, the scenarios added
    (names not recorded) and not given (recorded, not in this sweep)."""
    changes: list[dict] = []
    earlier = previous.get("inputs") or {}
    before = {e.get("name"): e for e in earlier.get("scenarios") or ()}
    now_names = []
    for entry in inputs["scenarios"]:
        now_names.append(entry["name"])
        old = before.get(entry["name"])
        if old is not None and old.get("sha256") != entry["sha256"]:
            changes.append(
                {
                    "option": "scenario file",
                    "scenario": entry["name"],
                    "file": entry["file"],
                    "before": old.get("sha256"),
                    "now": entry["sha256"],
                }
            )
    old_maps = {e.get("file"): e for e in earlier.get("maps") or ()}
    for entry in inputs["maps"]:
        old = old_maps.get(entry["file"])
        if old is None:
            continue
        for key in ("sha256", "image_sha256"):
            if old.get(key) != entry.get(key):
                what = "map file" if key == "sha256" else "map image"
                file = entry["file"] if key == "sha256" else entry.get("image")
                changes.append({"option": what, "file": file, "before": old.get(key), "now": entry.get(key)})
    if "defaults" in previous:
        changes += _defaults_changes(previous["defaults"], defaults)
    now_set = set(now_names)
    added = [name for name in now_names if name not in before] if "inputs" in previous else []
    missing = [name for name in before if name not in now_set]
    return changes, {"scenarios_added": added, "scenarios_not_given": missing}


def describe_change(change: dict) -> str:
    """One change of `resume_differences` in a few words."""
    option = change["option"]
    if option in ("scenario file", "map file", "map image"):
        who = change.get("scenario") or change.get("file")
        return f"{option} {who}: sha256 {_short(change['before'])} -> {_short(change['now'])}"
    return f"{option} {change['before']!r} -> {change['now']!r}"
