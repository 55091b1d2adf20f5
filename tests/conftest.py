"""Shared fixtures: paths into the repository and the seed maps."""

from pathlib import Path

import pytest
from hypothesis import settings

# The default suite is reproducible: hypothesis draws the same examples on every run (a red CI
# is a change in the code, not a new random draw). `pytest --hypothesis-profile=explore` draws
# new examples (and more, where a test does not set its own number) to look for counterexamples;
# pin what it finds as examples.
settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=1000)
settings.load_profile("default")

REPO = Path(__file__).resolve().parents[1]
SEED_DIR = REPO / "scenarios" / "seed"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def seed_scenarios():
    from archie_sim.scenario import load_scenarios

    return load_scenarios([SEED_DIR])


@pytest.fixture
def testing_planners(monkeypatch):
    """The test planners of `planner.testing` added to the registry, for this test only."""
    from planner import registry, testing

    monkeypatch.setattr(registry, "SPECS", {**registry.SPECS, **testing.SPECS})


SWEEP_SCRIPT = (
    "import sys; from planner import testing; testing.install(); "
    "from archie_sim.cli import main; sys.exit(main(sys.argv[1:]))"
)


def _kill_blocked_sweep(args, results, gate, rows: int, deadline_s: float) -> None:
    """Run ``archie-sim ARGS`` (test planners installed) in its own process group; ARGS use
    the ``testing-block`` planner with ``gate=GATE``, so the sweep finishes some tasks and then
    blocks for good. Once `results` holds `rows` data rows and a call has blocked, SIGKILL the
    whole group (the sweep, its workers or cluster): a kill that always lands mid-sweep.
    `deadline_s` only bounds a sweep that never gets there (a failure)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    process = subprocess.Popen(
        [sys.executable, "-c", SWEEP_SCRIPT, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    deadline = time.monotonic() + deadline_s
    try:
        while time.monotonic() < deadline:
            blocked = any(Path(gate).glob("blocked-*"))
            if blocked and results.exists() and len(results.read_bytes().splitlines()) >= 1 + rows:
                break
            if process.poll() is not None:
                pytest.fail(f"sweep ended before it was killed: {process.stderr.read().decode()[-2000:]}")
            time.sleep(0.02)
        else:
            pytest.fail(f"the sweep did not reach {rows} rows and a blocked call within {deadline_s} s")
        os.killpg(process.pid, signal.SIGKILL)
    finally:
        process.wait(timeout=30)
        process.stderr.close()


@pytest.fixture
def sweep_script() -> str:
    """Python code that runs ``archie-sim ARGV`` with the test planners installed."""
    return SWEEP_SCRIPT


@pytest.fixture
def kill_blocked_sweep():
    """`_kill_blocked_sweep(args, results, gate, rows, deadline_s)`: a sweep killed mid-run."""
    return _kill_blocked_sweep
