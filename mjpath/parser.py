"""The argument parser every verb uses: a bad argument is one line on stderr, exit 2."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

from learning.dqn.presets import get_preset
from learning.env_ids import EnvIdError, check_env_id


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line (no usage block).

    argparse prints the whole usage before the error; for a command line with a
    dozen options that buries the one line that says what is wrong. The usage is
    one ``--help`` away, and the line says so.
    """

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def env_id_arg(text: str) -> str:
    """argparse ``type`` of every ``--env``: a registered gymnasium id, never ``module:Env``."""
    try:
        return check_env_id(text, "--env")
    except EnvIdError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--env = ")) from None


def preset_arg(name: str) -> str:
    """argparse ``type`` of ``--preset``: any preset, the superseded research steps included."""
    try:
        return get_preset(name).name
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
