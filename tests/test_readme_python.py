"""The README's Python section runs, and a block followed by ``prints`` and a fenced block
prints exactly that (the same rule as the README's ``$ regenopt evaluate`` examples in
tests/test_cli_half_car.py: the text shown is the output). References for the full car's
numbers: the printed line is checked against regenopt.evaluate, and the four quarter cars the
text names against the quarter car's own evaluation."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

import regenopt as ro

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_section() -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index("\n## Python\n")
    return text[start:text.index("\n## ", start + 1)]


def _blocks(section: str) -> list[tuple[str, str | None]]:
    """(code, printed output or None) of each python block of the section, in order."""
    pattern = re.compile(r"^```python\n(.*?)^```\n(?:\nprints\n\n```\n(.*?)^```\n)?",
                         flags=re.S | re.M)
    return [(m.group(1), m.group(2)) for m in pattern.finditer(section)]


def test_readme_python_blocks_run_and_print_what_they_show():
    blocks = _blocks(_python_section())
    shown = [b for b in blocks if b[1] is not None]
    assert len(blocks) >= 2 and shown, "the Python section has no block with its output"
    namespace: dict = {}
    for code, printed in blocks:
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            exec(compile(code, str(README), "exec"), namespace)
        if printed is not None:
            assert buffer.getvalue() == printed, code
    # the full car of the README: the preset with the harvester at every corner
    assert namespace["car"] == ro.get_vehicle("zuo2013-full-car")
    perf = namespace["perf"]
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road, speed = ro.Road.iso8608_class("C"), ro.mph(60)
    again = ro.evaluate(ro.get_vehicle("zuo2013-full-car"),
                        {c: tr for c in ro.get_vehicle("zuo2013-full-car").corner_names},
                        road, speed)
    assert perf.power_electrical_W == pytest.approx(again.power_electrical_W, rel=1e-12)
    quarter = 4 * ro.evaluate(ro.get_vehicle("zuo2013-midsize"), tr, road,
                              speed).power_electrical_W
    assert f"four quarter cars would give {quarter:.2f} W" in _python_section().replace("\n", " ")
