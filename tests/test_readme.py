"""The README's Python examples run as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) >= 2
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {"__name__": "readme"})


def test_readme_opens_with_the_two_setup_commands():
    text = README.read_text()
    first = re.findall(r"```bash\n(.*?)```", text, re.S)[:2]
    assert "armsim run" in first[0] and "pip install" in first[0]
    assert "pytest" in first[1] and "pip install" in first[1]
