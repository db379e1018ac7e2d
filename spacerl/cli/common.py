"""What several commands print with: counted words, rounded values, the command line as typed."""

from __future__ import annotations

import shlex


def rounded(v):
    """A value for the eye: floats to 4 significant digits (lists of them too), the rest as is."""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)) and v and all(isinstance(x, float) for x in v):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    return v


def counted(count, word: str) -> str:
    """``1 episode``, ``2 episodes``."""
    return f"{count} {word}{'' if count == 1 else 's'}"


def command_as_typed(argv) -> str:
    """The command line as typed, less a '--baseline none' (for error messages that suggest a fix)."""
    out, skip = [], False
    for i, a in enumerate(argv):
        if skip:
            skip = False
            continue
        if a == "--baseline" and i + 1 < len(argv) and argv[i + 1] == "none":
            skip = True
            continue
        if a == "--baseline=none":
            continue
        out.append(a)
    return "spacerl " + shlex.join(out)
