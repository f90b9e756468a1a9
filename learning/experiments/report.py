"""A report to look at: ``index.html`` beside a run folder's outputs.

:func:`write_report` reads what ``scripts/demo.py`` (or any run) left in a folder
and writes one self-contained page beside it: the reliability table
(``reliability.json``), one row per flown path (``replay_<name>.json``), the path
plot (``paths.png``), the reward curves (every ``reward*.png``, e.g.
``train/reward.png``), any other figure, and every video playing inline
(``<video>``, ``compare.mp4`` first). Links are relative and the CSS is inline,
so the folder can be copied or served as it is. The learners' own records (each
``eval.json``, a tune ``search.json``, every ``metrics.csv`` as curves) are read by
:mod:`learning.experiments.report_runs`, so a DQN or BC / DAgger run, a sweep, a tune
search and a reproduce folder each get a page.

Before the page is written, :func:`check_links` parses it and checks that every
``src``/``href`` is a relative path to a file inside the folder; the same check
reads a page already on disk (:func:`check_report`).
"""

from __future__ import annotations

import dataclasses
import html
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import quote, unquote, urlsplit

from learning.experiments import report_runs
from sim.io.atomic import write_bytes_atomic

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".gif", ".svg", ".webp")
VIDEO_SUFFIXES = (".mp4", ".webm")
#: linked as data files, not shown
DATA_SUFFIXES = (".json", ".csv", ".md")
#: bytes read from one JSON file of the run (a replay report of a long flight is ~10 MB)
MAX_JSON_BYTES = 64 * 2**20
REPORT_NAME = "index.html"


class ReportError(ValueError):
    """A run folder that cannot be reported (missing, unreadable, or nothing in it)."""


@dataclass(frozen=True)
class RunContents:
    """What a report shows; paths are relative to the run folder.

    Attributes:
        run_dir: the run folder.
        reliability: the parsed ``reliability.json`` (``{"env_id", "rows": [...]}``) or None.
        flights: per flown path, the scalar summary of ``replay_<name>.json``.
        path_plots, reward_curves, figures: images (``paths*.png``, ``reward*.png``, others).
        videos: ``compare.mp4`` first, then the others by name.
        data: JSON, CSV and Markdown files, linked.
        evaluations: per ``eval.json`` (the run's own, a sweep's or reproduce's cells), by
            folder, its row (:func:`learning.experiments.report_runs.eval_row`).
        searches: per tune ``search.json``, one row per trial.
        presets: per preset file (``mjpath tune``'s ``best.json``), name, notes and result.
        metrics: every ``metrics.csv``, drawn as curves.
    """

    run_dir: Path
    reliability: dict[str, Any] | None
    flights: dict[str, dict[str, Any]]
    path_plots: tuple[PurePosixPath, ...]
    reward_curves: tuple[PurePosixPath, ...]
    figures: tuple[PurePosixPath, ...]
    videos: tuple[PurePosixPath, ...]
    data: tuple[PurePosixPath, ...]
    evaluations: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)
    searches: dict[str, list[dict[str, Any]]] = dataclasses.field(default_factory=dict)
    presets: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)
    metrics: tuple[PurePosixPath, ...] = ()

    @property
    def empty(self) -> bool:
        return not (
            self.reliability or self.flights or self.path_plots or self.reward_curves
            or self.figures or self.videos or self.evaluations or self.searches or self.presets
            or self.metrics
        )  # fmt: skip


def _read_json(path: Path) -> Any:
    try:
        with path.open("rb") as f:
            data = f.read(MAX_JSON_BYTES + 1)
    except OSError as exc:
        raise ReportError(f"{path}: cannot read ({exc.strerror})") from None
    if len(data) > MAX_JSON_BYTES:
        raise ReportError(f"{path}: larger than {MAX_JSON_BYTES >> 20} MiB")
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ReportError(f"{path}: not a JSON file ({type(exc).__name__})") from None


def _files(run_dir: Path, report_name: str) -> list[PurePosixPath]:
    """Every file under ``run_dir`` by relative path, hidden ones (temporaries) left out."""
    found = []
    for root, dirs, names in os.walk(run_dir):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        rel_root = Path(root).relative_to(run_dir)
        for name in sorted(names):
            rel = PurePosixPath(rel_root.as_posix(), name)  # "." parts drop out
            if not name.startswith(".") and str(rel) != report_name:
                found.append(rel)
    return found


def collect(run_dir: str | os.PathLike[str], report_name: str = REPORT_NAME) -> RunContents:
    """Look through ``run_dir`` for what :func:`render_html` shows."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ReportError(f"{run_dir}: not a folder")
    files = _files(run_dir, report_name)
    reliability = None
    if (run_dir / "reliability.json").is_file():
        reliability = _read_json(run_dir / "reliability.json")
        if not isinstance(reliability, dict) or not isinstance(reliability.get("rows"), list):
            raise ReportError(f"{run_dir / 'reliability.json'}: rows: expected a list of rows")
    flights = {}
    for rel in files:
        if rel.parent == PurePosixPath(".") and rel.name.startswith("replay_"):
            if rel.suffix == ".json":
                raw = _read_json(run_dir / rel)
                if isinstance(raw, dict):
                    flights[rel.stem.removeprefix("replay_")] = raw
    evaluations, searches, presets = {}, {}, {}
    for rel in files:
        if rel.name == "eval.json":
            raw = _read_json(run_dir / rel)
            if isinstance(raw, dict):
                name = run_dir.resolve().name if rel.parent == PurePosixPath(".") else rel.parent
                evaluations[str(name)] = report_runs.eval_row(raw)
        elif rel.name == "search.json":
            raw = _read_json(run_dir / rel)
            if isinstance(raw, dict) and report_runs.tune_rows(raw):
                searches[str(rel)] = report_runs.tune_rows(raw)
        elif rel.suffix == ".json" and rel.parent == PurePosixPath("."):
            raw = _read_json(run_dir / rel) if rel.name == "best.json" else None
            if isinstance(raw, dict) and raw.get("format") == "mjpath-preset-v1":
                presets[str(rel)] = {k: raw.get(k) for k in ("name", "notes", "result")}
    images = [f for f in files if f.suffix.lower() in IMAGE_SUFFIXES]
    videos = [f for f in files if f.suffix.lower() in VIDEO_SUFFIXES]
    videos.sort(key=lambda f: (f != PurePosixPath("compare.mp4"), str(f)))
    return RunContents(
        run_dir=run_dir,
        reliability=reliability,
        flights=flights,
        path_plots=tuple(f for f in images if f.name.startswith("paths")),
        reward_curves=tuple(f for f in images if f.name.startswith("reward")),
        figures=tuple(f for f in images if not f.name.startswith(("paths", "reward"))),
        videos=tuple(videos),
        data=tuple(f for f in files if f.suffix.lower() in DATA_SUFFIXES),
        evaluations=evaluations,
        searches=searches,
        presets=presets,
        metrics=tuple(f for f in files if f.name == "metrics.csv"),
    )


# -- the page ------------------------------------------------------------------------


def _num(digits: int, scale: float = 1.0) -> Callable[[Any], str]:
    """A formatter of ``scale * x`` with ``digits`` decimals; null/NaN read "n/a"."""

    def fmt(x: Any) -> str:
        if isinstance(x, bool) or not isinstance(x, int | float):
            return "n/a" if x is None else str(x)
        return f"{scale * x:.{digits}f}" if math.isfinite(x) else "n/a"

    return fmt


_pct = _num(1, 100.0)


#: reliability.json row key -> (column header, formatter); unknown keys follow as they are
RELIABILITY_COLUMNS: dict[str, tuple[str, Callable[[Any], str]]] = {
    "policy": ("policy", str),
    "trials": ("trials", str),
    "found_path_rate": ("found %", _pct),
    "collision_rate": ("collisions %", _pct),
    "mean_path_ratio": ("path / A*", _num(3)),
    "physics_trials": ("physics trials", str),
    "physics_found_path_rate": ("physics found %", _pct),
    "physics_collision_rate": ("physics collisions %", _pct),
    "seconds": ("time (s)", _num(1)),
}
#: replay summary key -> (column header, formatter)
FLIGHT_COLUMNS: dict[str, tuple[str, Callable[[Any], str]]] = {
    "reached_goal": ("reached goal", str),
    "n_contacts": ("contacts", str),
    "time_to_goal": ("time to goal (s)", _num(2)),
    "max_deviation": ("max deviation (mm)", _num(2, 1e3)),
    "rms_deviation": ("rms deviation (mm)", _num(2, 1e3)),
    "min_clearance": ("min clearance (m)", _num(3)),
    "realtime_factor": ("x real time", _num(0)),
}

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.7em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f3f3f3; }
figure { display: inline-block; margin: 0.5em 1em 1em 0; vertical-align: top; }
figure img, figure video { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; }
"""


def _href(rel: PurePosixPath) -> str:
    return html.escape(quote(str(rel)), quote=True)


def _table(
    table_id: str, rows: list[dict[str, Any]], columns: dict, first: str | None = None
) -> str:
    """An HTML table of ``rows``: the known ``columns`` in order, then other keys."""
    keys = [k for k in columns if any(k in r for r in rows)]
    keys += sorted({k for r in rows for k in r if k not in columns and k != first})
    head = ([first] if first else []) + [columns.get(k, (k,))[0] for k in keys]
    out = [
        f'<table id="{table_id}">',
        "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>",
    ]
    for r in rows:
        cells = [str(r.get(first, ""))] if first else []
        for k in keys:
            fmt = columns.get(k, (k, str))[1]
            cells.append(fmt(r[k]) if k in r else "")
        out.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _figure(rel: PurePosixPath, *, video: bool = False) -> str:
    caption = html.escape(str(rel))
    if video:
        media = (
            f'<video src="{_href(rel)}" controls muted loop playsinline preload="auto">'
            f'<a href="{_href(rel)}">{caption}</a></video>'
        )
    else:
        media = f'<a href="{_href(rel)}"><img src="{_href(rel)}" alt="{caption}"></a>'
    return f"<figure>{media}<figcaption>{caption}</figcaption></figure>"


def render_html(contents: RunContents, title: str | None = None) -> str:
    """The page for ``contents``, as text (links relative to ``contents.run_dir``)."""
    title = title or f"mjpath run: {contents.run_dir.resolve().name}"
    parts = [
        "<!doctype html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if contents.reliability is not None:
        rel = contents.reliability
        env = rel.get("env_id")
        parts.append("<h2>Reliability</h2>")
        if env:
            kwargs = rel.get("env_kwargs")
            about = f"{env} {json.dumps(kwargs, sort_keys=True)}" if kwargs else str(env)
            parts.append(f"<p>{html.escape(about)}</p>")
        rows = [r for r in rel["rows"] if isinstance(r, dict)]
        parts.append(_table("reliability", rows, RELIABILITY_COLUMNS))
    if contents.evaluations:
        parts.append("<h2>Evaluations</h2>")
        rows = [{"run": name, **row} for name, row in contents.evaluations.items()]
        cols = report_runs.columns(report_runs.EVAL_KEYS)
        parts.append(_table("evaluations", rows, cols, first="run"))
    for rel, rows in contents.searches.items():
        parts.append(f"<h2>Tune search: {html.escape(rel)}</h2>")
        parts.append(_table("search", rows, report_runs.columns(report_runs.TUNE_KEYS)))
    for rel, preset in contents.presets.items():
        parts.append(f"<h2>Preset file: {html.escape(rel)}</h2>")
        about = f"{preset['name']}: {preset['notes']}; result {json.dumps(preset['result'])}"
        parts.append(f"<p>{html.escape(about)}</p>")
    if contents.metrics:
        try:
            curves = report_runs.curves_html(contents.run_dir, contents.metrics)
        except (OSError, ValueError) as exc:
            raise ReportError(str(exc)) from None
        if curves:
            parts.append("<h2>Training curves (metrics.csv)</h2>")
            parts += curves
    if contents.flights:
        parts.append("<h2>Flights in MuJoCo dynamics</h2>")
        rows = [{"path": name, **summary} for name, summary in contents.flights.items()]
        rows = [{k: v for k, v in r.items() if k == "path" or k in FLIGHT_COLUMNS} for r in rows]
        parts.append(_table("flights", rows, FLIGHT_COLUMNS, first="path"))
    for heading, images in (
        ("Paths", contents.path_plots),
        ("Reward curves", contents.reward_curves),
        ("Figures", contents.figures),
    ):
        if images:
            parts.append(f"<h2>{heading}</h2>")
            parts += [_figure(rel) for rel in images]
    if contents.videos:
        parts.append("<h2>Videos</h2>")
        parts += [_figure(rel, video=True) for rel in contents.videos]
    if contents.data:
        parts.append("<h2>Data</h2><ul>")
        parts += [
            f'<li><a href="{_href(rel)}">{html.escape(str(rel))}</a></li>' for rel in contents.data
        ]
        parts.append("</ul>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


# -- links ---------------------------------------------------------------------------


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.links += [v for k, v in attrs if k in ("src", "href", "poster") and v is not None]


def check_links(page: str, base_dir: str | os.PathLike[str]) -> list[str]:
    """Problems with the page's ``src``/``href``/``poster`` links; empty when all are fine.

    A link must be a relative path (no scheme, host or leading ``/``) to an existing
    file inside ``base_dir``.
    """
    base = Path(base_dir).resolve()
    parser = _Links()
    parser.feed(page)
    problems = []
    for link in dict.fromkeys(parser.links):  # once each, in page order
        parts = urlsplit(link)
        if parts.scheme or parts.netloc or link.startswith("/"):
            problems.append(f"{link}: not a relative link")
            continue
        target = (base / unquote(parts.path)).resolve()
        if not target.is_relative_to(base):
            problems.append(f"{link}: outside the folder")
        elif not target.is_file():
            problems.append(f"{link}: missing")
    return problems


def check_report(path: str | os.PathLike[str]) -> list[str]:
    """:func:`check_links` of a report on disk, against its own folder."""
    path = Path(path)
    return check_links(path.read_text(encoding="utf-8"), path.parent)


def write_report(
    run_dir: str | os.PathLike[str], *, name: str = REPORT_NAME, title: str | None = None
) -> Path:
    """Write ``run_dir/name`` (atomically) and return its path.

    Raises:
        ReportError: ``run_dir`` is not a folder, holds nothing to show, a JSON
            file in it is unreadable, or a link of the page would not resolve.
    """
    if PurePosixPath(name).name != name or not name.endswith(".html"):
        raise ReportError(f"name: expected a file name ending in .html, got {name!r}")
    contents = collect(run_dir, name)
    if contents.empty:
        raise ReportError(
            f"{run_dir}: nothing to report (no eval.json, metrics.csv, search.json, "
            "reliability.json, replay_*.json, images or videos)"
        )
    page = render_html(contents, title)
    problems = check_links(page, contents.run_dir)
    if problems:  # a file vanished while the page was made, or a name that cannot be linked
        raise ReportError(f"{contents.run_dir / name}: {problems[0]}")
    out = contents.run_dir / name
    write_bytes_atomic(out, page.encode("utf-8"))
    return out
