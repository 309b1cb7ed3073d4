"""Project rules: planners/ never imports MuJoCo; the README and CI agree."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_planners_never_import_mujoco():
    code = (
        "import sys, pkgutil, importlib, planners\n"
        "for m in pkgutil.iter_modules(planners.__path__):\n"
        "    importlib.import_module('planners.' + m.name)\n"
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
