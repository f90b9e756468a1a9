"""Every relative link in README.md, RESULTS.md and docs/**/*.md points at a file that exists.

RESULTS.md is a table whose rows link chapters under docs/results/, and the chapters link
back and to each other: a renamed or moved chapter must fail here, not in a reader's browser.
Links to a heading (``file.md#anchor``, ``#anchor``) must name a heading of that file, with
GitHub's anchor rule. Links inside code (fences and inline spans) are not links.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
_CODE = re.compile(r"`[^`\n]*`")


def markdown_files(repo: Path = REPO) -> list[Path]:
    """README.md, RESULTS.md and every .md under docs/."""
    return [repo / "README.md", repo / "RESULTS.md", *sorted((repo / "docs").rglob("*.md"))]


def anchors(text: str) -> set[str]:
    """The heading anchors GitHub gives ``text``: lower case, punctuation dropped, spaces to
    hyphens, a repeated heading suffixed -1, -2, ..."""
    seen: dict[str, int] = {}
    out = set()
    for line in _FENCE.sub("", text).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = re.sub(r"[^\w\- ]", "", m[1].lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def broken_links(path: Path) -> list[str]:
    """The relative links of the markdown file ``path`` that resolve to nothing."""
    text = path.read_text(encoding="utf-8")
    bad = []
    for target in _LINK.findall(_CODE.sub("", _FENCE.sub("", text))):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto:
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        if not dest.exists():
            bad.append(f"{path.name}: {target} (no such file)")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest.read_text("utf-8")):
            bad.append(f"{path.name}: {target} (no such heading)")
    return bad


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_resolves(path):
    assert path.is_file()
    assert broken_links(path) == []


def test_the_results_table_links_every_chapter():
    results = (REPO / "RESULTS.md").read_text(encoding="utf-8")
    chapters = sorted((REPO / "docs" / "results").glob("*.md"))
    assert chapters
    for chapter in chapters:
        assert f"](docs/results/{chapter.name})" in results, chapter.name


def test_a_broken_link_or_anchor_is_reported(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "here.md").write_text(
        "# Here\n\n## A heading, twice\n\n## A heading, twice\n"
    )
    page = tmp_path / "README.md"
    page.write_text(
        "[ok](docs/here.md) [ok](docs/here.md#a-heading-twice-1) ![ok](docs/here.md)\n"
        "[web](https://example.org/x) `[code](missing.md)`\n\n```\n[fenced](missing.md)\n```\n"
        "[gone](docs/gone.md) ![gone](docs/gone.png) [bad anchor](docs/here.md#nowhere)\n"
    )
    assert broken_links(page) == [
        "README.md: docs/gone.md (no such file)",
        "README.md: docs/gone.png (no such file)",
        "README.md: docs/here.md#nowhere (no such heading)",
    ]
