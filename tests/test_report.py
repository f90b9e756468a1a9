"""index.html of a run folder: the table is there and every image and video loads in Chromium.

The browser checks run Debian's ``chromium`` headless on a copy of the page with a
small script added that marks, once every ``<img>``/``<video>`` has loaded or
failed, whether it loaded (an image with pixels, a video with a decoded frame);
``--dump-dom`` then shows the marks. ``make browser`` (run by ``.ci/run``) installs
chromium on a bare machine; without it these checks skip and say so.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from learning.experiments.report import check_report, write_report
from mjpath.commands.report import main as report_main

CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="headless Chromium is not installed (make browser, or as root: apt-get install -y chromium)",
)
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run", "--mute-audio",
)  # fmt: skip

#: marks each medium data-loaded="true|false" once all have settled, then the body
#: data-table-rows (rows of the reliability table as laid out) and data-checked="<count>";
#: no time-out, so a page whose media never settle stays unmarked
MARK_MEDIA = """<script>
(async () => {
  const media = [...document.querySelectorAll("img, video")];
  const settled = (e) => new Promise((done) => {
    if (e.tagName === "IMG") {
      if (e.complete) return done();
      e.addEventListener("load", done); e.addEventListener("error", done);
    } else {
      if (e.readyState >= 2 || e.error) return done();
      e.addEventListener("loadeddata", done); e.addEventListener("error", done);
    }
  });
  await Promise.all(media.map(settled));
  for (const e of media) {
    const ok = e.tagName === "IMG" ? e.complete && e.naturalWidth > 0
                                   : e.readyState >= 2 && e.videoWidth > 0;
    e.setAttribute("data-loaded", String(ok));
  }
  const rows = document.querySelectorAll("table#reliability tr").length;
  document.body.setAttribute("data-table-rows", String(rows));
  document.body.setAttribute("data-checked", String(media.length));
})();
</script>"""


def _fake_run(root: Path) -> Path:
    """A run folder shaped like scripts/demo.py's, with tiny images and videos."""
    run = root / "demo"
    (run / "train").mkdir(parents=True)
    rows = [
        {"policy": "dqn", "trials": 6, "found_path_rate": 0.5, "collision_rate": 0.25,
         "mean_path_ratio": 1.1, "physics_trials": 2, "physics_found_path_rate": 0.5,
         "physics_collision_rate": 0.0, "seconds": 1.5},
        {"policy": "astar", "trials": 6, "found_path_rate": 1.0, "collision_rate": 0.0,
         "mean_path_ratio": 1.0, "physics_trials": 2, "physics_found_path_rate": 1.0,
         "physics_collision_rate": 0.0, "seconds": 0.5},
    ]  # fmt: skip
    (run / "reliability.json").write_text(
        json.dumps({"env_id": "mjpath/UavGrid-D4-v0", "env_kwargs": {}, "rows": rows})
    )
    (run / "replay_astar.json").write_text(
        json.dumps({"reached_goal": True, "n_contacts": 0, "max_deviation": 0.012,
                    "min_clearance": 0.2, "time_to_goal": 4.5, "trajectory": {"t": [0.0]}})
    )  # fmt: skip
    rng = np.random.default_rng(0)
    iio.imwrite(run / "paths.png", rng.integers(0, 255, (24, 32, 3), dtype=np.uint8))
    iio.imwrite(run / "train" / "reward.png", rng.integers(0, 255, (20, 40, 3), dtype=np.uint8))
    frames = np.zeros((6, 32, 48, 3), np.uint8)
    frames[:, 8:24, 8:24] = 220
    for name in ("compare.mp4", "astar.mp4", "rrt connect.mp4"):  # a space: links are quoted
        iio.imwrite(run / name, frames, fps=6, codec="libx264", pixelformat="yuv420p")
    return run


def _browse(page: Path, *extra: str) -> str:
    """``chromium --dump-dom`` of a copy of ``page`` (same folder) with MARK_MEDIA added."""
    probe = page.with_name(".probe.html")
    probe.write_text(page.read_text().replace("</body>", MARK_MEDIA + "</body>"))
    profile = page.parent.parent / "chromium-profile"  # fresh per test (tmp_path)
    try:
        done = subprocess.run(
            [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--virtual-time-budget=20000",
             *extra, "--dump-dom", probe.as_uri()],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    finally:
        probe.unlink()
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def _media(dom: str) -> dict[str, str]:
    """``src`` -> data-loaded of every <img>/<video> in a dumped DOM."""
    assert re.search(r'<body[^>]*data-checked="\d+"', dom), "the media never settled"
    found = {}
    for tag in re.findall(r"<(?:img|video)\b[^>]*>", dom):
        src = html.unescape(re.search(r'src="([^"]*)"', tag).group(1))
        found[src] = re.search(r'data-loaded="(\w+)"', tag).group(1)
    return found


def test_report_shows_table_flights_plots_and_videos_with_relative_links(tmp_path):
    run = _fake_run(tmp_path)
    page = write_report(run)
    assert page == run / "index.html"
    text = page.read_text()
    assert '<table id="reliability">' in text and "<td>astar</td><td>6</td><td>100.0</td>" in text
    assert '<table id="flights">' in text and "<td>12.00</td>" in text  # max deviation in mm
    assert 'src="compare.mp4"' in text and 'src="rrt%20connect.mp4"' in text
    assert text.index("compare.mp4") < text.index("astar.mp4")  # the comparison first
    assert 'src="train/reward.png"' in text and 'src="paths.png"' in text
    assert str(tmp_path) not in text and "file:" not in text  # relative links only
    assert check_report(page) == []
    copy = tmp_path / "copied"
    shutil.copytree(run, copy)
    assert check_report(copy / "index.html") == []  # the folder travels as it is


def test_a_missing_file_is_caught(tmp_path):
    run = _fake_run(tmp_path)
    page = write_report(run)
    (run / "astar.mp4").unlink()
    (run / "train" / "reward.png").unlink()
    assert check_report(page) == ["train/reward.png: missing", "astar.mp4: missing"]
    page.write_text(page.read_text().replace('src="paths.png"', f'src="{run / "paths.png"}"'))
    assert f"{run / 'paths.png'}: not a relative link" in check_report(page)


def test_cli_writes_the_page_and_refuses_what_it_cannot_report(tmp_path, capsys):
    run = _fake_run(tmp_path)
    assert report_main([str(run)]) == 0
    assert capsys.readouterr().out.strip() == str(run / "index.html")
    empty = tmp_path / "empty"
    empty.mkdir()
    for argv, message in (
        ([str(empty)], "nothing to report"),
        ([str(tmp_path / "nope")], "not a folder"),
        ([str(run), "--name", "../x.html"], "name: expected a file name"),
    ):
        assert report_main(argv) == 1
        err = capsys.readouterr().err
        assert err.startswith("mjpath report: error: ") and message in err and err.count("\n") == 1
    assert not (empty / "index.html").exists()
    (run / "reliability.json").write_text("{broken")
    (run / "index.html").unlink()
    assert report_main([str(run)]) == 1
    assert "reliability.json: not a JSON file" in capsys.readouterr().err
    assert not (run / "index.html").exists()  # nothing half-written


@needs_chromium
def test_chromium_shows_the_table_and_loads_every_image_and_video(tmp_path):
    run = _fake_run(tmp_path)
    page = write_report(run)
    dom = _browse(page)
    assert re.search(r'<body[^>]*data-table-rows="3"', dom)  # header + dqn + astar
    media = _media(dom)
    assert media == {
        "paths.png": "true",
        "train/reward.png": "true",
        "compare.mp4": "true",
        "astar.mp4": "true",
        "rrt%20connect.mp4": "true",
    }
    shot = tmp_path / "shot.png"
    done = subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'profile-shot'}",
         "--window-size=1000,1400", f"--screenshot={shot}", page.as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    pixels = iio.imread(shot)
    assert pixels.shape[:2] == (1400, 1000) and pixels.std() > 5  # a page, not a blank


@needs_chromium
def test_chromium_check_catches_a_missing_video_and_image(tmp_path):
    run = _fake_run(tmp_path)
    page = write_report(run)
    (run / "astar.mp4").unlink()
    (run / "paths.png").write_bytes(b"not a png")  # present but broken: only a browser sees it
    media = _media(_browse(page))
    assert media["astar.mp4"] == "false" and media["paths.png"] == "false"
    assert media["compare.mp4"] == "true" and media["train/reward.png"] == "true"
