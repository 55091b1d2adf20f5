"""`planner` imports numpy and the standard library only (an allow-list), plus OMPL lazily in
its OMPL peer planners."""

import ast
import subprocess
import sys

ALLOWED = frozenset(sys.stdlib_module_names) | {"numpy", "planner"}
# the one optional dependency: imported inside `plan()` only, so `planner` imports without it
LAZY = {"ompl": ("planner/peers/ompl_planners.py",)}


def test_importing_every_planner_module_loads_only_allowed_packages():
    code = (
        "import sys\n"
        "before = set(sys.modules)\n"
        "import importlib, pkgutil, planner\n"
        "for m in pkgutil.walk_packages(planner.__path__, 'planner.'):\n"
        "    importlib.import_module(m.name)\n"
        "print('\\n'.join(sorted({n.split('.')[0] for n in set(sys.modules) - before})))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(out.stdout.split())
    assert {"planner", "numpy"} <= loaded
    assert sorted(loaded - ALLOWED) == []


def _imports(tree: ast.AST):
    """(top-level module name, line, inside a function) of every absolute import in `tree`."""

    def walk(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    yield alias.name.split(".")[0], child.lineno, in_function
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                yield child.module.split(".")[0], child.lineno, in_function
            yield from walk(child, inner)

    yield from walk(tree, False)


def test_planner_sources_import_only_allowed_packages(repo_root):
    offenders, lazy_seen = [], set()
    for path in sorted((repo_root / "planner").rglob("*.py")):
        relative = path.relative_to(repo_root).as_posix()
        for name, line, in_function in _imports(ast.parse(path.read_text(), str(path))):
            if name in ALLOWED:
                continue
            if relative in LAZY.get(name, ()) and in_function:
                lazy_seen.add(name)
                continue
            offenders.append(f"{relative}:{line}: {name}{'' if in_function else ' (at module level)'}")
    assert offenders == []
    assert lazy_seen == set(LAZY)  # the allowance is still needed (else drop it)


def test_the_import_scan_sees_nested_and_module_level_imports():
    tree = ast.parse("import os, scipy.sparse\nfrom shapely import geometry\ndef f():\n    import ompl\n")
    assert list(_imports(tree)) == [("os", 1, False), ("scipy", 1, False), ("shapely", 2, False), ("ompl", 4, True)]
