"""`provenance.git_commit` names a commit only for code that runs from a checkout's tracked files."""

import shutil
import subprocess

import pytest

from archie_sim.sweep.provenance import git_commit

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs the git command")


def _git(repo, *args) -> str:
    command = ["git", "-c", "user.name=t", "-c", "user.email=t@example.org", "-c", "commit.gpgsign=false", *args]
    return subprocess.run(command, cwd=repo, check=True, capture_output=True, text=True).stdout.strip()


@pytest.fixture
def checkout(tmp_path):
    """A checkout with a tracked package `pkg/` and, as `.ci/run` makes one, a git-ignored
    virtual environment holding an installed copy of it."""
    repo = tmp_path / "repo"
    (repo / "pkg").mkdir(parents=True)
    (repo / "pkg" / "__init__.py").write_text("X = 1\n")
    (repo / ".gitignore").write_text(".venv/\n")
    installed = repo / ".venv" / "lib" / "site-packages" / "pkg"
    installed.mkdir(parents=True)
    (installed / "__init__.py").write_text("X = 2\n")  # not the checkout's code
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "one")
    return repo


def test_the_checkouts_commit_for_its_tracked_package(checkout):
    head = _git(checkout, "rev-parse", "HEAD")
    assert git_commit(checkout / "pkg") == {"commit": head, "dirty": False}
    (checkout / "pkg" / "__init__.py").write_text("X = 3\n")
    assert git_commit(checkout / "pkg") == {"commit": head, "dirty": True}


def test_no_commit_for_an_installed_copy_inside_the_checkout(checkout):
    assert git_commit(checkout / ".venv" / "lib" / "site-packages" / "pkg") is None


def test_no_commit_for_untracked_code_or_outside_git(checkout, tmp_path):
    (checkout / "loose").mkdir()
    (checkout / "loose" / "__init__.py").write_text("")
    assert git_commit(checkout / "loose") is None
    (tmp_path / "elsewhere" / "pkg").mkdir(parents=True)
    assert git_commit(tmp_path / "elsewhere" / "pkg") is None
