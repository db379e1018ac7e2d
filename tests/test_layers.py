"""Which module may import which (issue 29): config is a leaf, the environments know no layer
above them, and a task's declared horizon is its Table 1 preset's."""

import ast
from pathlib import Path

import pytest

from spacerl.tasks import TASKS, _load

ROOT = Path(__file__).resolve().parents[1] / "spacerl"


def spacerl_imports(path: Path) -> set[str]:
    """The spacerl modules ``path`` imports, at the top or inside functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("spacerl"):
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("spacerl"))
    return out


def test_config_imports_nothing_of_spacerl_but_its_errors():
    assert spacerl_imports(ROOT / "config.py") == {"spacerl.errors"}
    assert spacerl_imports(ROOT / "state.py") == {"spacerl.errors"}


@pytest.mark.parametrize("path", sorted((ROOT / "envs").rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_environments_know_no_layer_above_them(path):
    allowed = ("spacerl.envs", "spacerl.errors", "spacerl.procs")
    above = {m for m in spacerl_imports(path) if not m.startswith(allowed)}
    if path == ROOT / "envs" / "__init__.py":
        above -= {"spacerl.tasks"}  # register_envs() delegates to the registry
    assert not above, f"{path} imports {above}"


@pytest.mark.parametrize("name", [n for n, s in TASKS.items() if s.vec_env is not None])
def test_a_native_task_declares_its_table_1_horizon(name):
    spec = TASKS[name]
    for entry in (spec.vec_env, spec.env):
        assert _load(entry).default_horizon == spec.preset.horizon
