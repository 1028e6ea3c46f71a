"""Two small benchmark reports with failures, and a strict reader of the report's HTML.

The reports: short episodes on the same suite and seed.

The simulator's step budget is small, so every episode ends early (a timeout or, for a
cross-floor episode, a target on an unexplored floor); re-simulating a failure with the same
settings reproduces its record exactly.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Callable
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest

from zonda.sim import SimConfig, run_benchmark

SIM = SimConfig(max_steps=30, width=80, height=60)
"""The settings both reports were run with (and that their pages must be built with)."""

SUITE, SEED, EPISODES = "static", 3, 2


@pytest.fixture(scope="session")
def reports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Report A (variant full) and report B (variant no-verify), as files and dictionaries."""
    folder = tmp_path_factory.mktemp("reports")
    out: dict[str, Any] = {"sim": SIM}
    for key, variant in (("a", "full"), ("b", "no-verify")):
        report = run_benchmark(
            SUITE, episodes=EPISODES, seed=SEED, ablations=variant, sim_config=SIM
        )
        data = report.to_dict()
        path = folder / f"{key}.json"
        path.write_text(json.dumps(data), encoding="utf-8")
        out[key], out[f"{key}_path"] = data, path
    return out


def failed(data: dict[str, Any]) -> list[dict[str, Any]]:
    """The failed episode records of a report."""
    return [e for v in data["variants"].values() for e in v["episodes"] if not e["success"]]


def copy_report(path: Path, data: dict[str, Any]) -> Path:
    """Write ``data`` as a JSON report at ``path``."""
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


# ----------------------------------------------------------------------- reading pages

VOID = {"meta", "img", "br", "hr", "link", "input", "source", "wbr"}
"""HTML's void elements: no end tag."""


class PageReader(HTMLParser):
    """Collects every start tag with its attributes and checks that tags nest and close."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.text: list[str] = []
        self.doctype = False

    def handle_decl(self, decl: str) -> None:
        self.doctype = self.doctype or decl.lower() == "doctype html"

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))

    def handle_endtag(self, tag: str) -> None:
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
            return
        self.stack.pop()

    def handle_data(self, data: str) -> None:
        self.text.append(data)

    def all(self, tag: str) -> list[dict[str, str | None]]:
        return [a for t, a in self.tags if t == tag]


def read_page(text: str) -> PageReader:
    """Parse a page; fails on tags that do not nest, are left open, or links that leave it."""
    reader = PageReader()
    reader.feed(text)
    reader.close()
    assert reader.doctype, "the page must start with <!DOCTYPE html>"
    assert not reader.errors, reader.errors
    assert not reader.stack, f"tags left open: {reader.stack}"
    for tag, attrs in reader.tags:
        for name in ("src", "href", "srcset", "action", "data", "poster"):
            value = (attrs.get(name) or "").strip().lower()
            assert not value.startswith(("http:", "https:", "//", "ftp:", "file:")), (tag, name)
    assert "http://" not in text and "https://" not in text, "the page names an external URL"
    return reader


def png_images(reader: PageReader) -> list[bytes]:
    """The decoded PNGs of every <img> (each must be an inline data URL)."""
    out = []
    for attrs in reader.all("img"):
        src = attrs.get("src") or ""
        prefix = "data:image/png;base64,"
        assert src.startswith(prefix), src[:40]
        data = base64.b64decode(src[len(prefix) :], validate=True)
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        out.append(data)
    return out


@pytest.fixture(scope="session")
def page_reader() -> Callable[[str], PageReader]:
    """`read_page`: parse a page and check its structure and links."""
    return read_page


@pytest.fixture(scope="session")
def page_pngs() -> Callable[[PageReader], list[bytes]]:
    """`png_images`: the decoded inline PNGs of a parsed page."""
    return png_images


@pytest.fixture(scope="session")
def helpers() -> Any:
    """`failed` and `copy_report`, for the test modules."""

    class Helpers:
        failed = staticmethod(failed)
        copy_report = staticmethod(copy_report)

    return Helpers
