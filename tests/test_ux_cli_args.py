"""The shared argument helpers live in spacerl.cli_args; the experiment CLI does not import spacerl.cli."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from spacerl import cli_args

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_experiment_cli_does_not_import_the_main_cli():
    assert "spacerl.cli" not in _imports(ROOT / "spacerl" / "experiments" / "cli.py")
    assert "spacerl.cli_args" in _imports(ROOT / "spacerl" / "experiments" / "cli.py")
    assert all("spacerl.cli_args" in _imports(p) for p in (ROOT / "spacerl" / "cli").glob("[!_]*.py")
               if p.stem not in ("common", "experiment"))
    code = ("import sys, argparse; import spacerl.experiments.cli as e; "
            "p = argparse.ArgumentParser(); e.add_experiment_parser(p.add_subparsers()); "
            "print('spacerl.cli' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("fn,text,ok", [
    (cli_args.positive_int, "3", 3), (cli_args.positive_int, "0", None), (cli_args.seed, "-1", None),
    (cli_args.number, "nan", None), (cli_args.non_negative, "-0.5", None), (cli_args.number, "-2.5", -2.5),
    (cli_args.setting, "delta=2e-4", ("delta", 2e-4)), (cli_args.setting, "critic-lr=x", ("critic_lr", "x")),
])
def test_argument_types(fn, text, ok):
    import argparse

    if ok is None:
        with pytest.raises(argparse.ArgumentTypeError):
            fn(text)
    else:
        assert fn(text) == ok
