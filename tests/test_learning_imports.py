"""The dependency rule: learning/ imports neither bha_twin nor mujoco (DESIGN.md)."""

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import learning

FORBIDDEN = ("bha_twin", "mujoco")


def test_no_forbidden_import_statement_in_learning():
    root = Path(learning.__file__).parent
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                assert n.split(".")[0] not in FORBIDDEN, f"{path.name} imports {n}"


def test_importing_all_of_learning_loads_neither_bha_twin_nor_mujoco():
    mods = [m.name for m in pkgutil.iter_modules(learning.__path__, "learning.")]
    assert {"learning.llm", "learning.goal_babbling", "learning.feedback", "learning.workspace"} <= set(mods)
    code = (
        "import importlib, sys\n"
        f"for m in {mods!r}: importlib.import_module(m)\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=str(Path(learning.__file__).parent.parent))
    assert r.returncode == 0, r.stdout + r.stderr
