"""A sweep terminated with SIGTERM (``kill PID``, a CI job cancelled) stops its worker
processes and exits 143; what it wrote stays and ``--resume`` finishes the sweep."""

import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from archie_sim.results import read_results
from archie_sim.scenario import save_scenario
from archie_sim.scenario.generate import generate_scenarios
from archie_sim.sweep import SweepOptions, run_sweep

COUNT = 6
FINISHED = 2


def _children(pid: int) -> set[int]:
    """The processes whose parent is `pid` (Linux /proc)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigterm_stops_the_workers_and_resume_finishes(tmp_path, testing_planners, sweep_script):
    gate = tmp_path / "gate"
    maps = tmp_path / "maps"
    for scenario in generate_scenarios(COUNT, 3, seed=5):
        save_scenario(scenario, maps / f"{scenario.name}.yaml")
    out = tmp_path / "out"
    planner = f"testing-block:after={FINISHED},gate={gate}"
    args = ["sweep", str(maps), "--planners", planner, "--no-sim", "--repeats", "1", "--jobs", "2"]
    args += ["--time-limit", "600", "--plots", "none", "--out", str(out)]
    process = subprocess.Popen(
        [sys.executable, "-c", sweep_script, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    results = out / "results.csv"
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # both workers blocked in a call, two rows written
            blocked = len(list(gate.glob("blocked-*")))
            if blocked >= 2 and results.exists() and len(results.read_bytes().splitlines()) >= 1 + FINISHED:
                workers = _children(process.pid)
                break
            assert process.poll() is None, process.stderr.read().decode()[-2000:]
            time.sleep(0.02)
        else:
            pytest.fail("the sweep did not block within 120 s")
        assert len(workers) >= 2
        os.kill(process.pid, signal.SIGTERM)  # the sweep alone, not its process group
        code = process.wait(timeout=60)
        deadline = time.monotonic() + 30
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = {w for w in workers if _alive(w)}
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        for w in workers:  # never leave a blocked worker behind, pass or fail
            if _alive(w):
                os.kill(w, signal.SIGKILL)
    stderr = process.stderr.read().decode()  # after the workers are gone: they share the pipe
    process.stderr.close()
    assert not left, f"workers still running after SIGTERM: {sorted(left)}"
    assert code == 143 and "terminated" in stderr
    assert len(read_results(results)) == FINISHED

    (gate / "release").touch()
    options = dict(
        paths=(str(maps),),
        planners=(planner,),
        out=out,
        simulate=False,
        repeats=1,
        time_limit=600.0,
        resume=True,
        plots="none",
    )
    run_sweep(SweepOptions(jobs=2, **options), stream=io.StringIO())
    assert len({r.key for r in read_results(results)}) == COUNT
