"""What armsim says on stderr besides errors: one line per note, in its own words.

Libraries warn in their own format (file, line, the source line: two lines or more), and some
warn about things that are real for the user: a font without the glyphs of a scenario's
name, say. :func:`install` routes every Python warning through :func:`say`: one line, said
once per process, the library's words kept short, the common ones put in ours."""

from __future__ import annotations

import re
import sys
import warnings

LINE_CHARS = 160  # the longest note printed
_said: set[str] = set()


def say(text: str) -> None:
    """Print ``armsim: note: text`` on stderr, once per process for the same text."""
    text = " ".join(str(text).split())
    if len(text) > LINE_CHARS:
        text = text[: LINE_CHARS - 3] + "..."
    if text not in _said:
        _said.add(text)
        print(f"armsim: note: {text}", file=sys.stderr, flush=True)


def _words(message: str, category: type[Warning]) -> str:
    """A warning's message in the project's words where it is a known one."""
    glyph = re.match(r"Glyph \d+ \((.*?)\) missing from font\(s\) (.+?)\.?$", message)
    if glyph:
        return (f"the figures' font ({glyph.group(2)}) has no glyph for some characters of the "
                f"scenario's name or text; they show as boxes in the PNGs")  # fmt: skip
    return f"{category.__name__}: {message}"


def _show(message, category, filename, lineno, file=None, line=None) -> None:
    say(_words(str(message), category))


def install() -> None:
    """Every warning from now on becomes a note (:func:`say`); GLFW's "no DISPLAY" is dropped
    (rendering is off-screen, and a failing backend is reported as an error)."""
    warnings.showwarning = _show
    warnings.filterwarnings("ignore", module="glfw")
