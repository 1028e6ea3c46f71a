"""Every ```python block of the guide and method pages runs as written.

Pages whose blocks a test module of their own runs (and checks the output of) are listed in
``TESTED_ELSEWHERE``; this module runs the blocks of every other page, so a new page cannot
slip through untested.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
_BLOCK = re.compile(r"^```python\n(.*?)^```", flags=re.S | re.M)

TESTED_ELSEWHERE = {
    "guide/quickstart.md": "tests/test_docs_site.py",
    "guide/plugins.md": "tests/test_docs_site.py",
    "guide/conventions.md": "tests/test_docs.py",
    "guide/habitat.md": "tests/adapters/test_habitat_agent.py",
    "guide/ros2.md": "tests/ros/test_docs.py",
    "guide/simulator.md": "tests/sim/test_docs.py",
    "method/agent.md": "tests/test_docs.py",
    "method/maps.md": "tests/maps/test_docs_maps.py",
    "method/mppi.md": "tests/control/test_mppi.py",
    "method/topology.md": "tests/topology/test_docs.py",
    "method/tracking.md": "tests/tracking/test_docs.py",
    "method/verify.md": "tests/verify/test_docs.py",
}


def _pages_with_blocks() -> list[str]:
    pages = []
    for folder in ("guide", "method"):
        for page in sorted((DOCS / folder).glob("*.md")):
            if _BLOCK.search(page.read_text(encoding="utf-8")):
                pages.append(f"{folder}/{page.name}")
    return pages


RUN_HERE = [p for p in _pages_with_blocks() if p not in TESTED_ELSEWHERE]

NEEDS = {"guide/viewer.md": "rerun"}
"""Pages whose examples need an optional extra: they skip where it is not installed."""


def test_every_page_with_code_is_run_somewhere():
    assert set(_pages_with_blocks()) == set(RUN_HERE) | set(TESTED_ELSEWHERE)
    for page, module in TESTED_ELSEWHERE.items():
        assert (DOCS / page).exists(), page
        text = (DOCS.parent / module).read_text(encoding="utf-8")
        assert Path(page).name in text, f"{module} does not name {page}"


@pytest.mark.parametrize("page", RUN_HERE)
def test_python_blocks_run(page, capsys):
    if page in NEEDS:
        pytest.importorskip(NEEDS[page])
    blocks = _BLOCK.findall((DOCS / page).read_text(encoding="utf-8"))
    namespace: dict[str, object] = {"__name__": "docs_page"}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/{page} (python block {i + 1})", "exec"), namespace)
    assert capsys.readouterr().out, f"docs/{page} printed nothing: its examples show no result"
