"""Every project module imports on its own, first, in a fresh module cache.

An import cycle only bites when a particular module is imported first (CI once met
``learning.evaluation.harness -> learning.dqn.train -> learning.dqn.train_log -> learning.evaluation.harness``);
the test suite's usual order hid it. Here each module is imported with every project
module dropped from ``sys.modules`` first (third-party packages stay loaded, so this
is cheap), in one subprocess.
"""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import REPO

_SCRIPT = r"""
import importlib, pathlib, sys
roots = ("sim", "learning", "planners", "mjpath")
names = sorted(
    ".".join(p.with_suffix("").parts) for r in roots for p in pathlib.Path(r).rglob("*.py")
    if p.name != "__main__.py"
)
failed = []
for name in names:
    for key in [k for k in sys.modules if k.split(".")[0] in roots]:
        del sys.modules[key]
    try:
        importlib.import_module(name.removesuffix(".__init__"))
    except Exception as exc:  # noqa: BLE001 - report every failure, not the first
        failed.append(f"{name}: {exc.__class__.__name__}: {exc}")
print(len(names))
print("\n".join(failed))
"""


def test_every_module_imports_first():
    proc = subprocess.run([sys.executable, "-c", _SCRIPT], cwd=REPO, capture_output=True, text=True,
                          timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    count, *failed = proc.stdout.strip().split("\n")
    assert int(count) > 100  # the walk found the tree
    assert not [f for f in failed if f], "\n".join(failed)
