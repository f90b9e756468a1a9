"""Convert a pickled mjpath 0.1 checkpoint (``checkpoint.pt``, ``resume.pt``) to safetensors.

    mjpath convert --trust runs/X/checkpoint.pt runs/X/checkpoint.safetensors

Converting unpickles OLD, so it is done only with ``--trust``: use it for files you
made yourself or whose source you know. Even then it unpickles with torch's restricted
unpickler (``weights_only=True``) allowing tensors, plain containers and NumPy arrays
only: a pickle that names any other callable is refused without running it. Exit 0
with the new format on stdout; 1 with one line on stderr (nothing written) otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learning.experiments.checkpoint_file import CheckpointError
from learning.experiments.checkpoint_legacy import convert
from mjpath.parser import ArgumentParser


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("old", type=Path, help="the pickled checkpoint of mjpath 0.1")
    parser.add_argument("new", type=Path, help="the .safetensors file to write (must not exist)")
    parser.add_argument("--trust", action="store_true", help="I know where OLD comes from")
    args = parser.parse_args(argv)
    try:
        fmt = convert(args.old, args.new, trust=args.trust)
    except (CheckpointError, OSError) as exc:
        print(f"mjpath convert: error: {exc}", file=sys.stderr)
        return 1
    print(f"{args.new}: {fmt}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
