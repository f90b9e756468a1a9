"""tests/data: the external ground truth is in the checkout, unaltered, and found by the code."""

from __future__ import annotations

import hashlib

import pytest

from sim.core.paths import external_data_dir, external_data_file
from tests.conftest import REPO, data_file

DATA = REPO / "tests" / "data"


def _sums() -> dict[str, str]:
    rows = (DATA / "SHA256SUMS").read_text().splitlines()
    return {name.removeprefix("tests/data/"): digest for digest, name in (r.split() for r in rows)}


def test_every_data_file_matches_its_recorded_sha256():
    sums = _sums()
    assert len(sums) == 12
    for name, digest in sums.items():
        assert hashlib.sha256((DATA / name).read_bytes()).hexdigest() == digest, name


def test_every_data_file_is_listed_in_the_sums_and_named_in_the_manifest():
    carried = {
        str(p.relative_to(DATA))
        for p in DATA.rglob("*")
        if p.is_file() and p.name not in ("MANIFEST.md", "SHA256SUMS")
    }
    assert carried == set(_sums())
    manifest = (DATA / "MANIFEST.md").read_text()
    for name in carried:
        assert name.split("/")[-1].split(".")[0] in manifest, name


def test_the_code_finds_tests_data_in_a_checkout(monkeypatch):
    monkeypatch.delenv("MJPATH_DATA", raising=False)
    assert external_data_dir() == DATA
    assert external_data_file("movingai/arena.map") == DATA / "movingai" / "arena.map"
    assert external_data_file("movingai/no-such.map") is None


def test_mjpath_data_replaces_tests_data(monkeypatch, tmp_path):
    (tmp_path / "movingai").mkdir()
    (tmp_path / "movingai" / "x.map").write_text("type octile\n")
    monkeypatch.setenv("MJPATH_DATA", str(tmp_path))
    assert external_data_dir() == tmp_path
    assert external_data_file("movingai/x.map") == tmp_path / "movingai" / "x.map"
    assert external_data_file("movingai/arena.map") is None


def test_a_missing_data_file_fails_the_test_instead_of_skipping_it(monkeypatch, tmp_path):
    monkeypatch.setenv("MJPATH_DATA", str(tmp_path))
    with pytest.raises(pytest.fail.Exception, match=r"test data missing: .*arena\.map"):
        data_file("movingai/arena.map")
