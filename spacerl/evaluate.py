"""Evaluation of a saved policy: episode return and cost, and a video of one episode."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from spacerl.checkpoint import load_policy
from spacerl.errors import SpaceRLError
from spacerl.policies import Policy
from spacerl.tasks import get_task, make_env


@dataclass
class EvalResult:
    returns: np.ndarray
    discounted_returns: np.ndarray
    costs: np.ndarray
    lengths: np.ndarray

    def summary(self) -> dict:
        def ms(a):
            return float(np.mean(a)), float(np.std(a))

        return {"episodes": len(self.returns), "return": ms(self.returns),
                "return_discounted": ms(self.discounted_returns), "cost": ms(self.costs),
                "length": ms(self.lengths)}


def load_run_policy(path: str | Path) -> tuple[Policy, dict, str | None]:
    """The policy of a run directory (final policy, else last checkpoint) or of a policy file.

    Returns (policy, info, task name if known).
    """
    path = Path(path)
    task = None
    if path.is_dir():
        from spacerl.rundir import policy_path, read_config

        cfg = read_config(path)
        task = cfg.task
        if not policy_path(path).is_file():
            raise SpaceRLError(f"{path} has no saved policy yet")
        path = policy_path(path)
    policy, info = load_policy(path)
    return policy, info, task or info.get("task")


#: A task for :func:`evaluate_policy` in any form, ``MODULE:FUNCTION`` included (:func:`spacerl.tasks.get_task`).
resolve_task = get_task


def check_video_path(path: str | Path) -> None:
    """Fail before any work when a video cannot be written (its format, or the writer missing)."""
    import importlib.util

    path = Path(path)
    if path.suffix.lower() not in (".gif", ".mp4"):
        raise SpaceRLError(f"cannot write a video as {path.suffix!r}: use .gif or .mp4")
    if path.suffix.lower() == ".mp4":
        try:
            import imageio.v3  # noqa: F401
        except ImportError:
            raise SpaceRLError("writing .mp4 needs 'pip install imageio[ffmpeg]'; or write a .gif") from None
        if importlib.util.find_spec("imageio_ffmpeg") is None and importlib.util.find_spec("av") is None:
            raise SpaceRLError("writing .mp4 needs an ffmpeg writer: 'pip install imageio[ffmpeg]'; or write a .gif")


def evaluate_policy(policy: Policy, task, episodes: int, seed: int = 0, gamma: float = 1.0,
                    deterministic: bool = False, env_kwargs: dict | None = None) -> EvalResult:
    """Score a saved policy: run ``episodes`` fresh episodes, one per environment copy, stepped
    together in rounds of at most the task's preferred number of copies (a SUMO task runs one
    process per copy); ``env_kwargs`` go to each environment. (Not ``Trainer.evaluate``, step 2
    of an update, nor ``Linearisation.evaluate``, a line search's trial of a step.)"""
    spec = get_task(task)
    per_round = max(1, min(episodes, spec.max_envs))
    gen = torch.Generator().manual_seed(seed)
    seeds = [int(s) for s in np.random.SeedSequence([seed, 7]).generate_state(episodes)]
    parts = []
    env = None
    for start in range(0, episodes, per_round):
        n = min(per_round, episodes - start)
        if env is None or env.num_envs != n:
            if env is not None:
                env.close()
            env = spec.make_vec(n, **(env_kwargs or {}))
            if env.horizon is None:
                env.close()
                raise SpaceRLError("evaluation needs an environment with a time limit (max_episode_steps)")
        parts.append(_episodes(policy, env, seeds[start:start + n], gen, gamma, deterministic))
    env.close()
    return EvalResult(*(np.concatenate(x) for x in zip(*parts)))


#: The old name of :func:`evaluate_policy`.
evaluate = evaluate_policy


def _episodes(policy: Policy, env, seeds, gen: torch.Generator, gamma: float, deterministic: bool):
    """One episode per copy of ``env``: returns, discounted returns, costs, lengths."""
    n = env.num_envs
    obs = env.reset(seeds)
    ret, disc, cost, length = (np.zeros(n) for _ in range(4))
    active = np.ones(n, dtype=bool)
    factor = np.ones(n)
    with torch.no_grad():
        while active.any():
            dist = policy.distribution(torch.as_tensor(obs, dtype=torch.float32))
            actions = (dist.mode() if deterministic else dist.sample(gen)).numpy()
            step = env.step(actions)
            ret += active * step.reward
            disc += active * factor * step.reward
            cost += active * step.cost
            length += active
            factor *= gamma
            active &= ~(step.terminated | step.truncated)
            obs = step.obs
    return ret, disc, cost, length


def record_video(policy: Policy, task, path: str | Path, seed: int = 0, deterministic: bool = False,
                 env_kwargs: dict | None = None) -> int:
    """Render one episode to ``path`` (.gif, or .mp4 when imageio-ffmpeg is installed); returns frames."""
    path = Path(path)
    check_video_path(path)
    env = make_env(task, render_mode="rgb_array", **(env_kwargs or {}))
    gen = torch.Generator().manual_seed(seed)
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    done = False
    with torch.no_grad():
        while not done:
            dist = policy.distribution(torch.as_tensor(np.asarray(obs)[None], dtype=torch.float32))
            action = (dist.mode() if deterministic else dist.sample(gen)).numpy()[0]
            obs, _, terminated, truncated, _ = env.step(action)
            frames.append(env.render())
            done = terminated or truncated
    fps = env.metadata.get("render_fps", 30)
    env.close()
    _write_video(path, frames, fps)
    return len(frames)


def _write_video(path: Path, frames, fps: int) -> None:
    import io

    from spacerl.io import atomic_write_bytes

    if path.suffix.lower() == ".mp4":
        try:
            import imageio.v3 as iio
        except ImportError:
            raise SpaceRLError("writing .mp4 needs 'pip install imageio[ffmpeg]'; or write a .gif") from None
        data = iio.imwrite("<bytes>", np.stack(frames), extension=".mp4", fps=fps)
        atomic_write_bytes(path, data)
        return
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    atomic_write_bytes(path, buf.getvalue())
