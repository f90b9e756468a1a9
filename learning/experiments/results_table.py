"""The ``## DQN`` table of RESULTS.md: render it from rows, merge rows into it.

A reproduce run renders a fresh section for the cells it ran (its run folder
gets that as ``RESULTS.md``). Publishing into the repository's RESULTS.md goes
through :func:`merge_section`, which replaces only the table rows and figure
blocks of the (experiment, preset) cells that were run and keeps every other row,
figure and paragraph byte for byte: a partial run never drops what it did not
measure.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.registry import EXPERIMENTS, target_met

SECTION = "## DQN\n"
_ROW = re.compile(r"^\| (?P<key>[^|]+?) \| `(?P<preset>[^`]+)` \|")


def _mean_std(values: list[float], percent: bool, digits: int = 1) -> str:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return "n/a"
    scale, unit = (100.0, " %") if percent else (1.0, "")
    return f"{v.mean() * scale:.{digits}f} ± {v.std() * scale:.{digits}f}{unit}"


def _budget(rows: list[dict[str, Any]]) -> str:
    steps = np.mean([r["train_steps"] for r in rows])
    episodes = np.mean([r["train_episodes"] for r in rows])
    return f"{steps / 1000:.0f}k steps, {episodes:.0f} ep., {len(rows)} seed{'s' * (len(rows) > 1)}"


def render_section(
    results: dict[str, Any], header: dict[str, Any], figures: str = "figures"
) -> str:
    """The ``## DQN`` section for ``results`` (reproduce.json's), images under ``figures/``."""
    lines = ["## DQN", "", f"Written by `mjpath reproduce{' --quick' if header['quick'] else ''}` "
             f"on {header['date']} in {header['seconds'] / 60:.1f} min ({header['note']}). Seeds "
             f"{header['seeds']}; reliability test {header['repeats']} x {header['trials']} greedy trials "
             f"(eval seed {header['eval_seed']}), found = reached the goal within the step limit, collided = "
             "at least one move refused for collision. Mean ± std over training seeds.", ""]  # fmt: skip
    if header.get("thesis_fraction", 1.0) != 1.0:
        lines += [f"Thesis presets trained on {header['thesis_fraction']:g} x their episode budgets "
                  "(reduced, to fit the session); ours on their own budgets.", ""]  # fmt: skip
    lines += ["| exp. | preset | budget | thesis | target | found | collisions | path / A* | mean return "
              "| train wall time | load | target met |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for exp in EXPERIMENTS:
        for name in exp.presets:
            rows = results.get(exp.key, {}).get(name)
            if rows is None:
                continue
            if isinstance(rows, str):
                lines.append(
                    f"| {exp.key} | `{name}` | | {exp.thesis} | {exp.target} | {rows} | | | | | | |"
                )
                continue
            col = lambda k, pct, d=1, rows=rows: _mean_std([r[k] for r in rows], pct, d)  # noqa: E731
            lines.append(
                f"| {exp.key} | `{name}` | {_budget(rows)} | {exp.thesis} | {exp.target} | {col('found_path_rate', True)} | "
                f"{col('collision_rate', True)} | {col('mean_path_ratio', False, 3)} | {col('mean_return', False)} | "
                f"{col('train_wall_time_s', False)} s | {col('load_average', False)} | "
                f"{target_met(exp, rows) if name.startswith('best') else '(thesis preset)'} |"
            )
    lines.append("")
    for exp in EXPERIMENTS:
        names = results.get(exp.key, {}).get("_figures", [])
        if names:
            lines += [f"### {exp.key}: {exp.title}", ""]
            lines += [f"![{Path(f).stem}]({figures}/{Path(f).name})" for f in names]
            lines.append("")
    return "\n".join(lines) + "\n"


def merge_section(old: str, new: str) -> str:
    """``old`` section with the table rows and figure blocks of ``new`` merged in.

    Rows are keyed by (experiment, preset): a row of ``new`` replaces its twin in
    ``old`` or is inserted after the last row of its experiment (in registry
    order); rows of cells ``new`` does not hold stay as they are. The images of a
    figure block (``### KEY: title``) of ``new`` replace the images of the same
    file name in ``old``'s block, the others are kept. A line saying which rows were
    re-measured, and by what run, is added under the first paragraph.
    """
    if not old.endswith("\n"):
        old += "\n"
    old_lines, new_lines = old.rstrip("\n").split("\n"), new.rstrip("\n").split("\n")
    new_rows = {_cell(x): x for x in new_lines if _cell(x)}
    out: list[str] = []
    for line in old_lines:
        cell = _cell(line)
        out.append(new_rows.pop(cell) if cell in new_rows else line)
    for cell, row in new_rows.items():  # cells the old table lacks
        rows = [i for i, x in enumerate(out) if _cell(x)]
        if not rows:
            raise ValueError("RESULTS.md: the ## DQN section has no table to merge into")
        before = [i for i in rows if _order(_cell(out[i])) <= _order(cell)]
        out.insert((before or rows)[-1] + 1, row)
    for key, block in _figure_blocks(new_lines).items():
        blocks = _figure_blocks(out)
        if key not in blocks:
            out += ["", *block]
            continue
        start, kept = out.index(blocks[key][0]), blocks[key]
        for image in (x for x in block if x.startswith("![")):
            same = [
                i for i, x in enumerate(kept) if x.startswith("![") and _image(x) == _image(image)
            ]
            kept = [*kept[: same[0]], image, *kept[same[0] + 1 :]] if same else [*kept, image]
        out[start : start + len(blocks[key])] = kept
    first_blank = out.index("", 2) if "" in out[2:] else len(out)
    note = next((x for x in new_lines if x.startswith("Written by")), "")
    cells = ", ".join(f"{k} `{p}`" for k, p in (_cell(x) for x in new_lines if _cell(x)))
    out.insert(first_blank, "")
    out.insert(first_blank + 1, f"Rows {cells} merged from a later run. {note}")
    return "\n".join(out) + old[len(old.rstrip("\n")) :]


def _image(line: str) -> str:
    """The file name an image line shows (the same figure under another folder is the same)."""
    return Path(line[line.index("(") + 1 : line.rindex(")")]).name


def _order(cell: tuple[str, str]) -> tuple[int, int]:
    """Registry order of a cell; an unknown preset after its experiment's known ones."""
    keys = [e.key for e in EXPERIMENTS]
    if cell[0] not in keys:
        return (len(keys), 0)
    presets = EXPERIMENTS[keys.index(cell[0])].presets
    return (keys.index(cell[0]), presets.index(cell[1]) if cell[1] in presets else len(presets))


def _cell(line: str) -> tuple[str, str] | None:
    m = _ROW.match(line)
    return (m["key"].strip(), m["preset"]) if m else None


def _figure_blocks(lines: list[str]) -> dict[str, list[str]]:
    """``### KEY: ...`` heading plus its image lines, per experiment key."""
    blocks: dict[str, list[str]] = {}
    for i, line in enumerate(lines):
        if line.startswith("### ") and ":" in line:
            j = i + 1
            while j < len(lines) and (lines[j] == "" or lines[j].startswith("![")):
                j += 1
            while j > i + 1 and lines[j - 1] == "":
                j -= 1
            blocks[line[4:].split(":")[0]] = lines[i:j]
    return blocks


def publish_section(section: str, path: Path) -> None:
    """Merge ``section`` into the ``## DQN`` section of the file ``path``; keep the rest."""
    from sim.io.atomic import write_bytes_atomic

    text = path.read_text() if path.is_file() else "# Results\n\n"
    start = text.find(SECTION)
    if start < 0:
        text = text.rstrip("\n") + "\n\n" + section
    else:
        end = text.find("\n## ", start + 1)
        end = len(text) if end < 0 else end + 1
        text = text[:start] + merge_section(text[start:end], section) + text[end:]
    write_bytes_atomic(path, text.encode())
