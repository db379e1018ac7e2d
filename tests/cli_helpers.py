"""Helpers shared by the command-line tests: run ``spacerl`` in-process and read its output."""

from spacerl.cli import main

SMALL = ["--batch-size", "1000", "--no-progress"]


def run(capsys, *args):
    """``spacerl ARGS`` in this process: (exit status, stdout, stderr)."""
    try:
        rc = main([str(a) for a in args])
    except SystemExit as exc:  # argparse
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def one_error(rc, err):
    """The single ``error: ...`` line of a failed command (exit status 2, no traceback)."""
    assert rc == 2, err
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1 and lines[0].startswith("error:") and "Traceback" not in err, err
    return lines[0]
