"""`planner` imports numpy and the standard library only."""

import subprocess
import sys

FORBIDDEN = ("pybullet", "matplotlib", "pandas", "yaml")


def test_planner_loads_no_heavy_dependency():
    code = (
        "import sys, pkgutil, importlib, planner\n"
        "for m in pkgutil.walk_packages(planner.__path__, 'planner.'):\n"
        "    importlib.import_module(m.name)\n"
        f"print(','.join(name for name in {FORBIDDEN!r} if name in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_planner_sources_do_not_import_them(repo_root):
    offenders = []
    for path in (repo_root / "planner").rglob("*.py"):
        for line in path.read_text().splitlines():
            words = line.strip().split()
            if len(words) >= 2 and words[0] in ("import", "from") and words[1].split(".")[0] in FORBIDDEN:
                offenders.append(f"{path.name}: {line.strip()}")
    assert offenders == []
