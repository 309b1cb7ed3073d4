"""The README's Python examples run as written, each in a fresh interpreter (as a user pastes
it: one example's registrations or imports cannot help another)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_has_its_examples():
    assert len(BLOCKS) >= 3
    assert any("@register" in b for b in BLOCKS), "the 'how to add a planner' recipe"


@pytest.mark.parametrize("block", BLOCKS, ids=[f"example{i + 1}" for i in range(len(BLOCKS))])
def test_readme_python_examples_run(block, tmp_path):
    res = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]


def test_readme_opens_with_the_two_setup_commands():
    text = README.read_text()
    first = re.findall(r"```bash\n(.*?)```", text, re.S)[:2]
    assert "armsim run" in first[0] and "pip install" in first[0]
    assert "pytest" in first[1] and "pip install" in first[1]
