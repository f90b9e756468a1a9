"""Every ``mjpath ...`` command the docs show parses, and a few cheap ones run.

The commands come from README.md (backtick spans and fenced lines), the command
column of RESULTS.md's first table, and docs/results/*.md (spans and fenced lines,
``\\`` continuations joined, the file's own ``NAME="..."`` shell variables expanded).
Each is turned into concrete argument lists by the rules in :func:`variants` and
handed to the real ``mjpath.cli.main`` in process, with argparse stopped right after a
successful ``parse_args``: the verb's dispatch runs (``train --algo pqn`` reaches
``train_pqn``'s parser), its ``type=`` checks run (an env id must be registered, a
preset must exist), its work does not. ``mjpath bench``'s benchmarks without options
of their own never call ``parse_args``, so there the benchmark's ``main`` is what is
stopped. A renamed or removed flag is an argparse error, and the test names the doc
line it came from.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import inspect
import io
import itertools
import re
import shlex
import sys
import types
from pathlib import Path
from unittest import mock

import pytest

from mjpath import cli
from mjpath.commands import bench

REPO = Path(__file__).resolve().parents[1]

#: whole-token placeholders of the docs -> a concrete value that parses
PLACEHOLDERS = {
    "S": "1",  # a training seed (--seed S)
    "k": "1",  # a scene seed (--seed k)
    "N": "1",  # a count or a seed
    "K": "3",  # --boxes K
    "D": "0.5",  # --delta D
    "L": "d4",  # --layout L
    "ID": "mjpath/UavGrid-D4-v0",  # --env ID
    "NAME": "best-d4",  # --preset NAME
    "C": "runs/x/checkpoint.safetensors",  # --checkpoint C
    "<same>": "runs/x/checkpoint.safetensors",
    "RUN_DIR": "runs/x",
    "ADDRESS": "127.0.0.1:6379",  # --ray ADDRESS
    "KEY=VALUE": "lr=0.001",  # --set KEY=VALUE
}
#: after these flags a token means something else (``--only C`` is experiment C)
AFTER_FLAG = {"--only": {"KEY": "D4-T2"}}
#: substrings: ``<run>`` in a path, ``$s`` the loop variable of RESULTS' arm row
SUBSTRINGS = {"<run>": "run", "$s": "0"}
#: ``{0,1,2}`` (shell brace expansion): its first element
BRACES = re.compile(r"\{([^{},]*),[^{}]*\}")
#: at most this many variants of one line (alternatives multiply)
MAX_VARIANTS = 64

#: spans that name a verb and some of its options in prose, not a command to run
FRAGMENTS = {
    "mjpath evaluate ... --mode dynamic [--set-env swept_clearance=0.005]":
        "an option added to the evaluate command of the line before",
    "mjpath results arm --acting": "names the option; the command is the table's",
    "mjpath train --preset-file": "names the option that reads tune's best.json",
    "mjpath evaluate --seed 0": "says which seed the evaluate runs used",
    "mjpath evaluate --repeats 1 --seed S": "the options of an evaluation named in prose",
    "mjpath render --checkpoint run/checkpoint.safetensors":
        "prose: the render verb takes such a checkpoint",
    "mjpath evaluate --checkpoint run/checkpoint.safetensors":
        "prose: the evaluate verb takes such a checkpoint (its env comes from the file)",
    "mjpath evaluate --acting greedy|memory": "names the option and its values",
    "mjpath scene random --layout arm-boxes": "prose: the demo draws such a scene",
    "mjpath evaluate --mode dynamic": "prose: the evaluation mode of the figures",
    "mjpath tune --resume": "prose: what --resume restores",
    "mjpath sweep --ray": "a benchmark's row label; the command is in the row's last column",
}  # fmt: skip


def doc_files() -> list[Path]:
    return [REPO / "README.md", REPO / "RESULTS.md", *sorted((REPO / "docs/results").glob("*.md"))]


def _results_first_table(text: str) -> str:
    """The command column of RESULTS.md's first table, one cell a line."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| experiment |"))
    header = [c.strip() for c in re.split(r"(?<!\\)\|", lines[start])[1:-1]]
    col = header.index("command")
    cells = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        cells.append(re.split(r"(?<!\\)\|", line)[1:-1][col])
    return "\n".join(cells)


def extract(path: Path) -> list[tuple[str, str]]:
    """``(where, command)`` for each ``mjpath ...`` of one doc file, whitespace folded."""
    text = path.read_text()
    name = path.relative_to(REPO).as_posix()
    if name == "RESULTS.md":
        text = _results_first_table(text)  # the chapters' commands are read from docs/results
    found: list[tuple[str, str]] = []
    shell_vars: dict[str, str] = {}
    in_fence = False
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        if line.startswith("```"):
            in_fence = not in_fence
        elif in_fence and (m := re.fullmatch(r'([A-Z_]+)="([^"]*)"', line)):
            shell_vars[m[1]] = m[2]
        elif in_fence and line.startswith("mjpath "):
            where = f"{name}:{i + 1}"
            while line.endswith("\\") and i + 1 < len(lines):
                i += 1
                line = line[:-1] + " " + lines[i].strip()
            for var, value in shell_vars.items():
                line = re.sub(rf"\${var}\b", value, line)
            found.append((where, line))
        i += 1
    for m in re.finditer(r"`(mjpath [^`]*)`", text):
        if name == "RESULTS.md":
            where = "RESULTS.md: first table"
        else:
            where = f"{name}:{text.count(chr(10), 0, m.start()) + 1}"
        found.append((where, " ".join(m[1].split())))
    return found


def _groups(tokens: list[str]) -> list[list[str]]:
    """Tokens cut into option groups: a ``--flag`` with the values after it."""
    groups: list[list[str]] = []
    for tok in tokens:
        if tok.startswith("-") or not groups:
            groups.append([tok])
        else:
            groups[-1].append(tok)
    return groups


def variants(command: str) -> list[list[str]]:
    """The concrete argument lists (verb first) one doc command stands for.

    Rules: ``\\|`` is ``|``; a ``# comment`` ends the line; optional parts ``[...]`` are
    included (their flags must exist too); ``...`` is dropped, as an alternative too;
    ``a|b|c`` in a token gives one list per alternative; a lone ``|`` between two option
    groups (``--checkpoint C | --planner X``) gives one list with each group; then the
    :data:`PLACEHOLDERS`, :data:`SUBSTRINGS` and :data:`BRACES` substitutions.
    """
    text = command.replace("\\|", "|")
    for old, new in SUBSTRINGS.items():
        text = text.replace(old, new)
    text = BRACES.sub(r"\1", text)
    tokens = shlex.split(text.replace("[", " ").replace("]", " "), comments=True)
    assert tokens[0] == "mjpath", command
    tokens = [t for t in tokens[1:] if t != "..."]
    groups = _groups(tokens)
    choices: list[list[list[str]]] = []  # per group: its alternatives (each a token list)
    k = 0
    while k < len(groups):
        group = groups[k]
        if group[-1] == "|" and k + 1 < len(groups):  # --a X | --b Y
            choices.append([*_alternatives(group[:-1]), *_alternatives(groups[k + 1])])
            k += 2
            continue
        choices.append(_alternatives(group))
        k += 1
    out = []
    for pick in itertools.islice(itertools.product(*choices), MAX_VARIANTS):
        tokens = [t for part in pick for t in part]
        out.append([_concrete(tokens[j - 1] if j else "", t) for j, t in enumerate(tokens)])
    return out


def _alternatives(group: list[str]) -> list[list[str]]:
    """``--planner a|b|...`` -> ``[[--planner, a], [--planner, b]]``."""
    per_token = [[a for a in t.split("|") if a and a != "..."] if "|" in t else [t] for t in group]
    return [list(p) for p in itertools.product(*per_token)]


def _concrete(previous: str, token: str) -> str:
    if previous in AFTER_FLAG:
        return AFTER_FLAG[previous].get(token, token)
    return PLACEHOLDERS.get(token, token)


class _Parsed(Exception):
    """Raised where the verb's work would begin: its arguments parsed."""


def parse_check(argv: list[str]) -> str | None:
    """None when ``mjpath argv`` parses; else what argparse (or the verb) said."""
    real_parse_args = argparse.ArgumentParser.parse_args

    def stop_after_parse(self, args=None, namespace=None):
        real_parse_args(self, args, namespace)
        raise _Parsed

    def stopped(*_):  # a benchmark without options of its own: bench's parse is done
        raise _Parsed

    def import_benchmark(name):
        module = importlib.import_module(name)
        if name.startswith("mjpath.benchmarks.") and not inspect.signature(module.main).parameters:
            return types.SimpleNamespace(main=lambda: stopped())
        return module

    err = io.StringIO()
    with (
        mock.patch.object(argparse.ArgumentParser, "parse_args", stop_after_parse),
        mock.patch.object(
            bench, "importlib", types.SimpleNamespace(import_module=import_benchmark)
        ),
        mock.patch.object(sys, "argv", ["mjpath"]),
        contextlib.redirect_stderr(err),
        contextlib.redirect_stdout(io.StringIO()),
    ):
        try:
            rc = cli.main(argv)
        except _Parsed:
            return None
        except SystemExit as exc:
            if exc.code == 0 and {"-h", "--help"} & set(argv):
                return None
            return err.getvalue().strip() or f"exit {exc.code}"
    if rc == 0 and argv[:2] == ["train", "--experimental"]:
        return None  # the listing is its answer (train.main); nothing is trained
    return err.getvalue().strip() or f"returned {rc} without reaching argparse"


def doc_commands() -> list[tuple[str, str]]:
    return [wc for path in doc_files() for wc in extract(path)]


def _is_mention(command: str) -> bool:
    """``mjpath <verb>`` alone, in prose: the verb is checked, there is nothing to parse."""
    words = command.split()
    return len(words) == 2 or words[1].startswith("<") or command in FRAGMENTS


COMMANDS = [(w, c) for w, c in doc_commands() if not _is_mention(c)]


@pytest.mark.parametrize(("where", "command"), COMMANDS, ids=[f"{w} {c}"[:90] for w, c in COMMANDS])
def test_doc_command_parses(where, command):
    for argv in variants(command):
        problem = parse_check(argv)
        assert problem is None, f"{where}: `{command}` as {argv}: {problem}"


def test_every_doc_source_gives_commands_and_the_prose_mentions_name_verbs():
    per_file = {}
    for where, command in doc_commands():
        per_file.setdefault(where.split(":")[0], []).append(command)
        if _is_mention(command):
            verb = command.split()[1]
            assert verb in cli.VERBS or verb in ("--help", "<verb>:"), f"{where}: {command}"
    assert len(per_file["README.md"]) >= 30 and len(per_file["RESULTS.md"]) >= 15
    assert {"docs/results/imitation.md", "docs/results/arm_boxes.md"} <= set(per_file)
    stale = set(FRAGMENTS) - {c for _, c in doc_commands()}
    assert not stale, f"FRAGMENTS lists spans no doc has any more: {stale}"


def test_a_renamed_flag_fails_the_check():
    assert (
        parse_check(["scene", "random", "--layout", "d4", "--seed", "1", "--out", "s.json"]) is None
    )
    problem = parse_check(
        ["scene", "random", "--layout", "d4", "--seed", "1", "--out", "s.json", "--no-such-flag"]
    )
    assert problem is not None and "unrecognized arguments: --no-such-flag" in problem
    # through the dispatch of train to its learners, and from a doc line's notation
    (argv,) = variants("mjpath train --algo pqn --preset pqn-d4 [--no-such-flag] --seed S")
    assert argv == ["train", "--algo", "pqn", "--preset", "pqn-d4", "--no-such-flag", "--seed", "1"]
    assert "--no-such-flag" in parse_check(argv)
    assert "--no-such-flag" in parse_check(["bench", "dqn", "--no-such-flag"])


def test_a_bad_value_or_verb_fails_the_check():
    assert "no-such-preset" in parse_check(["train", "--preset", "no-such-preset"])
    assert "nope" in parse_check(["bench", "nope"])
    assert "unknown verb" in parse_check(["nope"])
    assert "unrecognized arguments: --steps" in parse_check(["bench", "world", "--steps", "5"])


def test_the_notation_rules():
    assert variants("mjpath bench world\\|envs\\|...") == [["bench", "world"], ["bench", "envs"]]
    assert variants("mjpath evaluate --checkpoint C | --planner astar --trials N") == [
        ["evaluate", "--checkpoint", "runs/x/checkpoint.safetensors", "--trials", "1"],
        ["evaluate", "--planner", "astar", "--trials", "1"],
    ]
    assert variants("mjpath sweep --grid g.json [--ray [auto|ADDRESS]]  # comment") == [
        ["sweep", "--grid", "g.json", "--ray", "auto"],
        ["sweep", "--grid", "g.json", "--ray", "127.0.0.1:6379"],
    ]
    assert variants("mjpath results arm --seed $s --checkpoint runs/c/B__{0,1,2}/x") == [
        ["results", "arm", "--seed", "0", "--checkpoint", "runs/c/B__0/x"]
    ]


def _run(argv: list[str]) -> int:
    with mock.patch.object(sys, "argv", ["mjpath"]):
        return cli.main(argv)


def test_cheap_doc_commands_run(tmp_path, capsys):
    """README's scene / plan / replay / evaluate lines, run on a tiny budget."""
    scene, path = str(tmp_path / "s.json"), str(tmp_path / "p.json")
    assert (
        _run(["scene", "random", "--layout", "d4", "--seed", "1", "--delta", "0.5", "--out", scene])
        == 0
    )
    assert _run(["scene", "validate", scene]) == 0
    assert _run(["scene", "info", scene]) == 0
    assert _run(["plan", "--scene", scene, "--planner", "astar", "--seed", "1", "--out", path]) == 0
    report = str(tmp_path / "report.json")
    assert _run(["replay", "--scene", scene, "--path", path, "--json", report]) == 0
    out = str(tmp_path / "eval.json")
    argv = ["evaluate", "--planner", "astar", "--env", "mjpath/UavGrid-D1-v0", "--trials", "5",
            "--repeats", "1", "--json", out]  # fmt: skip
    assert _run(argv) == 0
    for f in (scene, path, report, out):
        assert Path(f).stat().st_size > 0


def test_readme_lists_every_benchmark():
    (line,) = [c for w, c in extract(REPO / "README.md") if c.startswith("mjpath bench world\\|")]
    listed = line.split()[2].replace("\\|", "|").split("|")
    assert sorted(listed) == sorted([*bench.available(), "all"])
