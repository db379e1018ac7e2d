"""Argument helpers shared by the command lines (``spacerl`` and ``spacerl experiment``).

The argparse types turn bad values into one-line messages; :class:`OneLineErrorParser` prints
them as ``error: ...`` with exit status 2; :func:`check_output` fails before any work when an
output path cannot be written. Neither command-line module imports the other for these.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

from spacerl.errors import SpaceRLError


class OneLineErrorParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one ``error: ...`` line and exit status 2."""

    def error(self, message):
        self.exit(2, f"error: {message} (see '{self.prog} --help')\n")


def _integer_at_least(text: str, minimum: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a {what} integer, got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected a {what} integer, got {text!r}")
    return value


def positive_int(text: str) -> int:
    return _integer_at_least(text, 1, "positive")


def non_negative_int(text: str) -> int:
    """An integer ≥ 0 (e.g. a number of retries)."""
    return _integer_at_least(text, 0, "non-negative")


def integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def seed(text: str) -> int:
    value = integer(text)
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"expected a seed from 0 to 2**63 - 1, got {text!r}")
    return value


def number(text: str, non_negative: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or (non_negative and value < 0):
        raise argparse.ArgumentTypeError(f"expected a {'non-negative ' if non_negative else ''}finite number, got {text!r}")
    return value


def positive_numbers(text: str) -> float | list[float]:
    """A positive number, or several separated by commas (``0.05,0.05,0.01``)."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected positive numbers separated by commas, got {text!r}") from None
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected positive finite numbers, got {text!r}")
    return values[0] if len(values) == 1 else values


def non_negative(text: str) -> float:
    return number(text, non_negative=True)


def setting(text: str) -> tuple[str, object]:
    """``key=value`` for ``--set``; the value is read as JSON when it parses, else as a string."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected key=value, got {text!r}")
    key, raw = text.split("=", 1)
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key.strip().replace("-", "_"), value


def env_arg(text: str) -> tuple[str, object]:
    """``key=value`` for ``--env-arg``: a keyword argument of the environment (value as in ``--set``)."""
    key, value = setting(text)
    if not key.isidentifier():
        raise argparse.ArgumentTypeError(f"{key!r} is not a keyword argument name")
    return key, value


def check_output(path, what: str, is_dir: bool) -> None:
    """Fail before any work when an output path cannot be written."""
    p = Path(path)
    if is_dir and p.exists() and not p.is_dir():
        raise SpaceRLError(f"{what} {p} exists and is not a directory")
    if not is_dir and p.is_dir():
        raise SpaceRLError(f"{what} {p} is a directory")
    parent = p if is_dir else p.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise SpaceRLError(f"cannot write {what} {p}: {parent} is not a writable directory")
