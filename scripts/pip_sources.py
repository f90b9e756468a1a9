"""Print pip's configured package sources as uv options, for `make setup`.

uv does not read pip.conf or PIP_* variables; this machine's pip finds some wheels
(the torch CPU build) only through them. Prints nothing where pip has none set, so uv
then uses PyPI, as pip would. Several sources get ``--index-strategy
unsafe-best-match`` (pip's own behaviour: the best version from any source); the lock's
hashes still pin every file, so a source cannot substitute a different one.
"""

from __future__ import annotations

import shlex
import subprocess
import sys


def uv_options(config_list: str) -> list[str]:
    """uv options from the output of ``pip config list``."""
    options: list[str] = []
    for line in config_list.splitlines():
        key, _, value = line.partition("=")
        name = key.rsplit(".", 1)[-1]
        flag = {"index-url": "--index-url", "extra-index-url": "--extra-index-url",
                "find-links": "--find-links"}.get(name)  # fmt: skip
        for item in value.strip().strip("'\"").split():  # pip quotes the whole list
            pair = [flag, item]
            if flag and not any(options[i : i + 2] == pair for i in range(len(options))):
                options += pair
    if sum(o in ("--extra-index-url", "--find-links") for o in options):
        options += ["--index-strategy", "unsafe-best-match"]
    return options


def main() -> int:
    listed = subprocess.run([sys.executable, "-m", "pip", "config", "list"],
                            capture_output=True, text=True, check=False).stdout  # fmt: skip
    print(shlex.join(uv_options(listed)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
