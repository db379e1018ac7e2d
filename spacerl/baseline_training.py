"""Making the paper's three kinds of baseline policy with this library's own algorithms (docs/specification.md §4).

* ``cost``: PCPO with a zero cost limit, giving J_C(π_B) ≈ 0 (and a sub-optimal reward);
* ``reward``: TRPO, ignoring the cost, giving J_C(π_B) > h_C;
* ``near``: PCPO with the task's own limit, giving J_C(π_B) ≈ h_C.

Each is trained for a small budget (so it stays sub-optimal), then measured on fresh episodes;
the policy file records the measured J_R and J_C and the command that made it.
"""

from __future__ import annotations

import shlex
from pathlib import Path

from spacerl.baselines import TRAINED_KINDS
from spacerl.checkpoint import save_policy
from spacerl.config import TABLE1
from spacerl.errors import SpaceRLError
from spacerl.evaluate import evaluate
from spacerl.tasks import env_id, task_name

KIND_SETTINGS = {
    "cost": {"algo": "pcpo", "h_c": 0.0},
    "reward": {"algo": "trpo"},
    "near": {"algo": "pcpo"},
}


def _check_same_training(run_dir: Path, task: str, kind: str, batch_size: int, seed: int) -> None:
    """Refuse to resume a run that is not this baseline's training (another task, kind or batch)."""
    from spacerl.api import read_config

    cfg = read_config(run_dir)
    want = {"task": task, "algo": KIND_SETTINGS[kind]["algo"], "seed": seed}
    if "h_c" in KIND_SETTINGS[kind]:
        want["h_c"] = KIND_SETTINGS[kind]["h_c"]
    have = {k: getattr(cfg, k) for k in want}
    if have != want or cfg.batch_size != batch_size:
        raise SpaceRLError(f"{run_dir} holds another training ({have}, batch {cfg.batch_size}); "
                           f"give an empty --run-dir to train the {kind} baseline of {task}")


def train_baseline(task: str, kind: str, updates: int, batch_size: int, out: str | Path, seed: int = 0,
                   eval_episodes: int = 1000, progress: bool = True, run_dir: str | Path | None = None) -> dict:
    """Train a baseline of ``kind`` for ``task`` and write it to ``out``; returns its measured info.

    The training run goes to ``run_dir`` when given (kept), else to a temporary directory. A
    ``run_dir`` that already holds a checkpoint of this task and kind is resumed until it has
    ``updates`` updates, so a baseline can be trained further across sessions.
    """
    import tempfile

    from spacerl.api import train

    if kind not in TRAINED_KINDS:
        raise SpaceRLError(f"unknown baseline kind {kind!r}; choose cost, reward or near")
    env_id(task)
    name = task_name(task)
    out = Path(out)
    from spacerl.trainer import CHECKPOINT

    with tempfile.TemporaryDirectory() as tmp:
        if run_dir is not None and (Path(run_dir) / CHECKPOINT).is_file():
            _check_same_training(Path(run_dir), name, kind, batch_size, seed)
            result = train(task, run_dir=run_dir, updates=updates, resume=True, progress=progress)
        else:
            result = train(task, run_dir=run_dir or Path(tmp) / "run", updates=updates, batch_size=batch_size,
                           seed=seed, progress=progress, **KIND_SETTINGS[kind])
    preset = TABLE1.get(name)
    gamma = preset.gamma if preset else 0.995
    ev = evaluate(result.policy, task, eval_episodes, seed=seed + 1, gamma=gamma).summary()
    info = {
        "task": name, "kind": kind, "algo": KIND_SETTINGS[kind]["algo"], "updates": updates,
        "batch_size": batch_size, "seed": seed,
        "J_R": ev["return_discounted"][0], "J_R_std": ev["return_discounted"][1],
        "J_C": ev["cost"][0], "J_C_std": ev["cost"][1],
        "undiscounted_return": ev["return"][0], "eval_episodes": eval_episodes,
        "h_c": preset.h_c if preset else None,
        "command": f"spacerl baseline train --task {name} --kind {kind} --updates {updates} "
                   f"--batch-size {batch_size} --seed {seed} --out {shlex.quote(str(out))}",
    }
    save_policy(out, result.policy, **info)
    return info
