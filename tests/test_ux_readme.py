"""The README's custom-environment example runs as written (with fewer updates), prints the
start and summary lines, and its eval command works."""

import re
import subprocess
import sys
from pathlib import Path

from spacerl.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


def _block_after(marker: str, lang: str) -> str:
    text = README.read_text()
    rest = text[text.index(marker):]
    m = re.search(rf"```{lang}\n(.*?)```", rest, flags=re.S)
    return m.group(1)


def test_pendulum_example_runs_and_evaluates(tmp_path, monkeypatch, capsys):
    code = _block_after("Save this as `pendulum_cost.py`", "python")
    assert "updates=30" in code
    (tmp_path / "pendulum_cost.py").write_text(code.replace("updates=30", "updates=2"))
    out = subprocess.run([sys.executable, "pendulum_cost.py"], cwd=tmp_path, capture_output=True, text=True,
                         check=False)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert "4,000 samples per update" in lines[0], lines
    assert "update 2" in lines[-1] and "J_C" in lines[-1] and "J_D" in lines[-1], lines
    command = _block_after("Evaluate the policy with the factory", "bash").strip()
    args = command.split()[1:]
    assert args[:2] == ["eval", "runs/pendulum"]
    monkeypatch.chdir(tmp_path)
    monkeypatch.delitem(sys.modules, "pendulum_cost", raising=False)
    rc = main([*args[:-1], "2"])  # --episodes 2
    res = capsys.readouterr()
    assert rc == 0, res.err
    assert "length 200" in res.out
