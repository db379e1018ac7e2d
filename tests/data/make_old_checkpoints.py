"""Made tests/data/checkpoints_0352cb7/ with the code of commit 0352cb7 (before the run state
became a dataclass, issue 29): for each algorithm, a run stopped after 1 update (its
config.json, progress.csv and checkpoint) and the rows of the same run trained to 3 updates
uninterrupted. tests/test_checkpoint_compat.py resumes the former and expects the latter.

    PYTHONPATH=. python tests/data/make_old_checkpoints.py
"""

import shutil
from pathlib import Path

import spacerl

OUT = Path(__file__).parent / "checkpoints_0352cb7"
ALGOS = {"space": "builtin:cost", "d-pcpo": "builtin:cost", "pretrain": "builtin:cost", "cpo": None}
KW = dict(batch_size=500, policy_hidden=[8], torch_threads=1, seed=5, progress=False, tensorboard=False)

if __name__ == "__main__":
    for algo, baseline in ALGOS.items():
        dest = OUT / algo
        shutil.rmtree(dest, ignore_errors=True)
        spacerl.train("PointCircle", algo=algo, baseline=baseline, run_dir=dest / "part", updates=1, **KW)
        spacerl.train("PointCircle", algo=algo, baseline=baseline, run_dir=dest / "full", updates=3, **KW)
        for p in (dest / "part").iterdir():
            if p.name not in ("config.json", "progress.csv", "checkpoint.safetensors"):
                shutil.rmtree(p) if p.is_dir() else p.unlink()
        shutil.copy(dest / "full" / "progress.csv", dest / "expected_progress.csv")
        shutil.rmtree(dest / "full")
