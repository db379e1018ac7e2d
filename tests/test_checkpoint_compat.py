"""Checkpoints written before the run state became a dataclass (issue 29) still resume, exactly.

tests/data/checkpoints_0352cb7/ was made by tests/data/make_old_checkpoints.py with the code of
commit 0352cb7, whose checkpoints store the training loop's state as a dict of string keys:
for each algorithm (SPACE's h_D, the d-variant's λ, pre-training's phase and J_R(π_B), CPO's
line search) a run stopped after one update, and the rows of the same run trained to three
updates without stopping. Resumed by today's code, the run gives those rows.
"""

import csv
import json
import math
import shutil
import struct
from pathlib import Path

import pytest

import spacerl
from spacerl.trainer import TIMING_COLUMNS

DATA = Path(__file__).parent / "data" / "checkpoints_0352cb7"


def _rows(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: ("nan" if v.lower() == "nan" else v) for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def _stored_state(path):
    data = Path(path).read_bytes()
    n = struct.unpack("<Q", data[:8])[0]
    return json.loads(json.loads(data[8:8 + n])["__metadata__"]["spacerl"])["state"]


@pytest.mark.parametrize("algo", ["space", "d-pcpo", "pretrain", "cpo"])
def test_a_checkpoint_of_the_old_code_resumes_exactly(algo, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(DATA / algo / "part", run)
    assert isinstance(_stored_state(run / "checkpoint.safetensors"), dict)  # the old format: a dict of keys
    spacerl.train(run_dir=run, resume=True, updates=3, progress=False, tensorboard=False)
    got, want = _rows(run / "progress.csv"), _rows(DATA / algo / "expected_progress.csv")
    # the old code's columns, exactly; episode_length (added later) is empty in the old row, filled in the new
    assert len(got) == 3 and [{k: r[k] for k in want[0]} for r in got] == want
    assert [r["episode_length"] for r in got] == ["", "50.0", "50.0"]
    state = _stored_state(run / "checkpoint.safetensors")
    assert state["update"] == 3 and math.isfinite(state["h_d"])
