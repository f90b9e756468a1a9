"""README's layout block is the tree: every package folder is listed, and every listed path exists."""

from __future__ import annotations

import re

from tests.conftest import REPO

ROOTS = ("sim", "learning", "planners", "mjpath")


def layout_paths(readme: str) -> set[str]:
    """The paths that open the lines of the code block under ``## Layout``."""
    section = readme.split("## Layout", 1)[1].split("\n## ", 1)[0]
    block = section.split("```", 2)[1]
    return {m.group(1).rstrip("/") for m in re.finditer(r"^(\S+/?)\s", block, re.M)}


def package_folders() -> set[str]:
    """Every package folder two levels down (``sim/core``), and the roots themselves."""
    out = set()
    for root in ROOTS:
        for init in (REPO / root).glob("*/__init__.py"):
            out.add(init.parent.relative_to(REPO).as_posix())
    return out


def missing_and_stale(listed: set[str], folders: set[str]) -> tuple[set[str], set[str]]:
    missing = {f for f in folders if f not in listed and f.split("/")[0] not in listed}
    stale = {p for p in listed if not (REPO / p).exists()}
    return missing, stale


def test_the_layout_lists_every_package_and_nothing_else():
    listed = layout_paths((REPO / "README.md").read_text())
    missing, stale = missing_and_stale(listed, package_folders())
    assert not missing, f"packages missing from README's layout: {sorted(missing)}"
    assert not stale, f"README's layout names paths that do not exist: {sorted(stale)}"
    assert {"sim/core", "learning/dqn", "learning/pqn"} <= listed


def test_the_check_catches_a_new_package_and_a_gone_one():
    """The sibling: a package the block leaves out, and a line for a folder that is gone."""
    listed = layout_paths((REPO / "README.md").read_text())
    missing, stale = missing_and_stale(listed - {"sim/core"} | {"sim/teleport"}, package_folders())
    assert missing == {"sim/core"} and stale == {"sim/teleport"}
