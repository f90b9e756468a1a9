"""The front door's presets: ``mjpath train --help`` shows what to pick and fits a screen;
the superseded research steps stay runnable by name with their configs unchanged."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from learning.dqn.config import config_to_dict
from learning.dqn.presets import EXPERIMENTAL, FRONT, PRESETS, get_preset
from mjpath.commands import train as train_cli
from tests.conftest import REPO

#: every preset as main had it (cdba21e) before the split; never regenerated: a preset's
#: config is the command of its checkpoints and published figures
SNAPSHOT = json.loads((REPO / "tests" / "snapshots" / "presets_cdba21e.json").read_text())[
    "presets"
]


@pytest.mark.parametrize("name", sorted(SNAPSHOT))
def test_every_preset_keeps_its_config_bit_for_bit(name):
    preset = get_preset(name)
    # key order too: env_kwargs go into checkpoints in their order
    assert json.dumps(config_to_dict(preset.config)) == json.dumps(SNAPSHOT[name]["config"])
    assert (preset.source, preset.notes) == (SNAPSHOT[name]["source"], SNAPSHOT[name]["notes"])


def test_no_preset_was_added_or_lost_and_each_is_shown_or_superseded():
    assert set(PRESETS) == set(SNAPSHOT)
    front = [n for names in FRONT.values() for n in names]
    assert len(front) == len(set(front)) and not set(front) & set(EXPERIMENTAL)
    assert set(front) | set(EXPERIMENTAL) == set(PRESETS)
    assert all(replaced_by in front for replaced_by, _ in EXPERIMENTAL.values())
    # one preset of ours per experiment, but D4 T2 also shows the default
    ours = {exp: [n for n in names if n.startswith("best")] for exp, names in FRONT.items()}
    assert all(len(v) == 1 for k, v in ours.items() if not k.startswith("D4 T2")), ours
    assert train_cli.DEFAULT_PRESET in front


def _help(*argv: str) -> str:
    proc = subprocess.run([sys.executable, "-m", "mjpath", "train", *argv], cwd=REPO, text=True,
                          capture_output=True, env={**os.environ, "COLUMNS": "80"}, timeout=60)  # fmt: skip
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    return proc.stdout


def test_train_help_lists_the_front_presets_and_fits_a_screen():
    text = _help("--help")
    lines = text.splitlines()
    assert len(lines) <= 45 and max(map(len, lines)) <= 80, (len(lines), max(map(len, lines)))
    words = set(text.replace(",", " ").split())
    assert {n for names in FRONT.values() for n in names} <= words
    assert not set(EXPERIMENTAL) & words, set(EXPERIMENTAL) & words
    assert "--experimental" in text


def test_experimental_lists_the_superseded_presets_with_what_replaced_them():
    listing = _help("--experimental").splitlines()
    assert [line.split()[0] for line in listing] == list(EXPERIMENTAL)
    for line in listing:
        assert f"(-> {EXPERIMENTAL[line.split()[0]][0]})" in line and len(line) <= 100
    full = _help("--experimental", "--help")
    assert all(name in full for name in EXPERIMENTAL) and "best-c-boxes-refusal" in full


@pytest.mark.parametrize("name", sorted(EXPERIMENTAL))
def test_a_superseded_preset_still_trains_by_name_with_its_config(name):
    args = train_cli.make_parser().parse_args(["--preset", name])
    assert train_cli.build_config(args) == get_preset(name).config


def test_an_unknown_preset_is_one_line_pointing_at_the_listing(capsys):
    with pytest.raises(SystemExit) as exc:
        train_cli.main(["--preset", "best-c-boxes-nope"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1
    assert "best-c-boxes-nope" in err[0] and "--experimental" in err[0]
