"""Project rules: planners/ never imports MuJoCo; the run's core (sim/) never imports the
application (sim/app/); no two modules import each other; modules stay short; the README and
CI agree."""

import ast
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_planners_never_import_mujoco():
    code = (
        "import sys, pkgutil, importlib, planners\n"
        "for m in pkgutil.walk_packages(planners.__path__, 'planners.'):\n"
        "    importlib.import_module(m.name)\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('mujoco', 'dm_control'))\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, f"planners imported {out.stdout} {out.stderr}"
    for path in (ROOT / "planners").rglob("*.py"):
        text = path.read_text()
        assert not re.search(r"^\s*(import|from)\s+(mujoco|dm_control)\b", text, re.M), path


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    commands = re.findall(r"```(?:bash|sh)\n(.*?)```", readme, re.S)
    test_cmd = next(c.strip() for c in commands if "pytest" in c)
    assert test_cmd in ci


def _imports() -> dict[str, set[str]]:
    """The project modules each project module imports (anywhere in it, functions included;
    imports only for type checkers aside)."""
    files = {}
    for path in [*(ROOT / "planners").rglob("*.py"), *(ROOT / "sim").rglob("*.py")]:
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        files[name.removesuffix(".__init__")] = path
    deps = {}
    for name, path in files.items():
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                node.body = []
        found = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and not node.level:
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    found.add(full if full in files else node.module)
            elif isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
        deps[name] = {d for d in found if d in files and d != name}
    return deps


def test_no_import_cycles():
    """No module reaches itself through its imports (a package importing its own submodules
    to register them is the one direction allowed: its submodules import a sibling, never the
    package)."""
    deps = _imports()
    cycles, state = [], {}  # state: 1 on the current path, 2 done

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(deps[node]):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join([*stack[stack.index(nxt) :], nxt]))
            elif nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for name in sorted(deps):
        if name not in state:
            visit(name, [name])
    assert not cycles, cycles


def test_the_core_never_imports_the_application():
    deps = _imports()
    core = {m: ds for m, ds in deps.items() if not m.startswith("sim.app") and m != "sim.__main__"}
    bad = {m: sorted(d for d in ds if d.startswith("sim.app")) for m, ds in core.items()
           if any(d.startswith("sim.app") for d in ds)}  # fmt: skip
    assert not bad, bad


def test_modules_stay_short():
    """One concept per module: none over 500 lines."""
    long = {
        str(p.relative_to(ROOT)): n
        for p in [*(ROOT / "planners").rglob("*.py"), *(ROOT / "sim").rglob("*.py")]
        if (n := len(p.read_text().splitlines())) > 500
    }
    assert not long, long
