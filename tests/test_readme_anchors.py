"""Every internal link of README.md (``](#anchor)``) points at one of its headings, by the
anchor GitHub gives that heading: a section renamed must take its links along."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def github_anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading's text: inline markup dropped, lower case,
    every character but letters, digits, ``_``, ``-`` and spaces removed, spaces as ``-``."""
    text = re.sub(r"`([^`]*)`", r"\1", heading)  # code spans keep their text
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # links keep their text
    text = re.sub(r"[^\w\- ]", "", text.strip().lower())
    return text.replace(" ", "-")


def anchors(markdown: str) -> set[str]:
    """The anchors of every heading outside fenced code blocks (a ``# comment`` in a shell
    block is no heading); a repeated heading gets ``-1``, ``-2``... as on GitHub."""
    found: set[str] = set()
    counts: dict[str, int] = {}
    fenced = False
    for line in markdown.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        m = re.match(r"#{1,6} +(.+?) *#* *$", line)
        if fenced or not m:
            continue
        base = github_anchor(m.group(1))
        n = counts.get(base, 0)
        counts[base] = n + 1
        found.add(base if n == 0 else f"{base}-{n}")
    return found


def test_the_anchor_rule_on_known_headings():
    assert github_anchor("Spatial arms (`arm=darci`, `arm=iiwa`, `arm=panda`)") == (
        "spatial-arms-armdarci-armiiwa-armpanda")
    assert github_anchor("Which failures were avoidable (`clutter-feasibility`)") == (
        "which-failures-were-avoidable-clutter-feasibility")
    assert github_anchor("Quick start (fresh machine, Python 3.11)") == (
        "quick-start-fresh-machine-python-311")
    assert anchors("# A\n```\n# not a heading\n```\n## A\n") == {"a", "a-1"}


def test_every_internal_link_of_the_readme_points_at_a_heading():
    text = README.read_text(encoding="utf-8")
    links = re.findall(r"\]\(#([^)\s]+)\)", text)
    assert links  # the README links its own sections
    missing = sorted(set(links) - anchors(text))
    assert not missing, f"README links to no heading: {missing}"
