"""benchmarks/critic_passes.py: the explained variance and the report's statistics (no training)."""

import importlib.util
import json
from pathlib import Path

import numpy as np

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "critic_passes.py"
_spec = importlib.util.spec_from_file_location("critic_passes", _PATH)
cp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cp)


def test_explained_variance_per_head():
    rng = np.random.default_rng(0)
    targets = rng.normal(size=(3, 1000)) * np.array([[1.0], [10.0], [0.1]])
    values = np.stack([targets[0],  # exact: 1
                       np.full(1000, targets[1].mean()),  # the mean: 0
                       targets[2] + rng.normal(scale=0.1, size=1000)])  # noise of the targets' own size: ≈ 0
    ev = cp.explained_variance(targets, values)
    assert ev[0] == 1.0
    assert abs(ev[1]) < 1e-12
    assert abs(ev[2]) < 0.15
    # a head whose targets do not vary has no explained variance (a batch without cost)
    flat = cp.explained_variance(np.ones((3, 10)), np.zeros((3, 10)))
    assert np.isnan(flat).all()


def test_report_averages_each_shadow_over_the_window_then_across_shadows(tmp_path):
    rows = []
    for update in (1, 2, 3):
        for stream, fit, base in ((100, "default 5:2048", 0.5), (101, "default 5:2048", 0.7), (110, "1:400", 0.2)):
            rows.append(dict(update=update, fit=fit, stream=stream, seconds=float(update),
                             ev_reward=base + 0.1 * update, ev_cost=float("nan"), ev_divergence=base))
    path = tmp_path / "m.json"
    path.write_text(json.dumps(dict(task="T", algo="space", baseline="b", batch_size=10, seed=0, threads=1,
                                    rows=rows)))
    text = cp.report(str(path), window=2)
    lines = [ln for ln in text.splitlines() if ln.startswith("| 1–2 ")]
    # shadows' window means 0.65 and 0.85: mean 0.75, sample std 0.141; a cost head with no variance shows "–"
    assert lines[0] == "| 1–2 | default 5:2048 | 2 | 0.750 ± 0.141 | – | 0.600 ± 0.141 | 1.50 |"
    assert lines[1] == "| 1–2 | 1:400 | 1 | 0.350 | – | 0.200 | 1.50 |"  # one shadow: no spread
    assert any(ln.startswith("| 3–3 | default 5:2048 | 2 | 0.900 ± 0.141 |") for ln in text.splitlines())
