"""Digest of every deterministic planner's answers: status, lengths and waypoints.

Plans every scenario under the given paths with each planner through the public
`archie-sim plan --json` interface and prints one SHA-256 per planner and one over all,
so that a refactoring can prove it changed no answer:

    python bench/plan_digest.py scenarios/seed /tmp/gen200

Floats are hashed by `repr`, so a single bit of difference in any length or waypoint
changes the digest. Timing fields are left out.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

PLANNERS = ("bintree", "bintree-plus", "optimal", "grid-astar")
KEYS = ("scenario", "planner", "status", "length", "optimal_length", "ratio", "waypoints", "min_clearance", "collides")


def digest(planner: str, paths: list[str]) -> tuple[str, int, str]:
    """(planner, number of records, hex digest) of `plan --json` over `paths`."""
    out = subprocess.run(
        [sys.executable, "-m", "archie_sim", "plan", *paths, "--planner", planner, "--json"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    records = [json.loads(line) for line in out.splitlines() if line.strip()]
    records.sort(key=lambda r: r["scenario"])
    h = hashlib.sha256()
    for record in records:
        h.update(repr([record[k] for k in KEYS]).encode())
    return planner, len(records), h.hexdigest()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", help="scenario files or folders")
    parser.add_argument("--planners", default=",".join(PLANNERS))
    args = parser.parse_args()
    planners = args.planners.split(",")
    with ThreadPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(lambda p: digest(p, args.paths), planners))
    total = hashlib.sha256()
    for planner, count, hexdigest in rows:
        print(f"{planner:<14} {count:>5} records  {hexdigest[:16]}")
        total.update(hexdigest.encode())
    print(f"{'all':<14} {'':>5}          {total.hexdigest()[:16]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
