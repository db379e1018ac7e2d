"""Run ids after the traffic tasks' new default settings (issue 23): a run directory committed
under the old defaults (results/quick/runs) is not found again as a run of the same grid on the
new ones, so re-running a figure's command runs it anew; the other tasks' ids do not move."""

from __future__ import annotations

from pathlib import Path

import pytest

from spacerl.experiments.grids import ENV_REVISIONS, expand

RUNS = Path(__file__).resolve().parent.parent / "results" / "quick" / "runs"
FIGURES = ("fig10", "fig11", "fig12", "fig13", "fig14", "fig15", "table2")


def test_committed_traffic_runs_are_not_taken_for_runs_on_the_new_settings():
    if not RUNS.is_dir():
        pytest.skip("no committed results in this checkout")
    committed = {p.name for p in RUNS.iterdir() if p.name.split("-")[0] in ENV_REVISIONS}
    assert len(committed) > 50  # the quick grid's traffic runs are there ...
    ids = {s.run_id for n in FIGURES for s in expand(n, sorted(ENV_REVISIONS), 5)}
    assert not ids & committed  # ... and none of them has the id of a run on the new settings


def test_the_revision_enters_the_hash_and_nothing_else(monkeypatch):
    import spacerl.experiments.grids as grids

    spec = expand("fig10", ["Grid"], 1, batch_size=10_000)[0]  # results/quick's grid batch (50 × 10,000)
    new = spec.run_id
    monkeypatch.setattr(grids, "ENV_REVISIONS", {})
    old = spec.run_id
    assert new != old and new.rsplit("-", 1)[0] == old.rsplit("-", 1)[0]  # same readable name, new hash
    if RUNS.is_dir():
        assert old in {p.name for p in RUNS.iterdir()}  # without it: the committed run's id
