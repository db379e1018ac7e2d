"""Image observations: the sampler keeps uint8 pixels, keeps final states only where episodes
ended, and an update in small chunks trains on them (docs/specification.md §5.8: car-racing needs this)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import spacerl
from spacerl.algorithms import resolve_config
from spacerl.baselines import BaselineSet
from spacerl.config import TrainConfig
from spacerl.trainer import Trainer


class PixelEnv(gym.Env):
    """An 8×8×3 uint8 picture of a dot that the action moves; reward for the dot's right-ward
    motion, cost when it is in the left half; 6 to 12 steps per episode."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(0, 255, (8, 8, 3), np.uint8)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def _obs(self):
        img = np.zeros((8, 8, 3), np.uint8)
        img[3:5, int(np.clip(self.x, 0, 7))] = (255, 128, 7)
        return img

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t, self.length = 4.0, 0, int(self.np_random.integers(6, 13))
        return self._obs(), {}

    def step(self, action):
        dx = float(np.clip(np.asarray(action).reshape(-1)[0], -1, 1))
        self.x = float(np.clip(self.x + dx, 0, 7))
        self.t += 1
        return self._obs(), dx, self.t >= self.length, False, {"cost": float(self.x < 4)}


ENV_ID = "spacerl_test/Pixels-v0"
if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=PixelEnv, max_episode_steps=12, disable_env_checker=True)


def test_sampler_keeps_pixels_as_uint8_and_final_states_only_where_episodes_end(tmp_path):
    cfg = resolve_config(TrainConfig(task=ENV_ID, algo="trpo", batch_size=480, num_envs=8, policy_hidden=[8]))
    trainer = Trainer(cfg, ENV_ID, BaselineSet([]), tmp_path)
    batch = trainer.collect(0)
    assert batch.obs.dtype == np.uint8 and batch.obs.shape == (60, 8, 8, 8, 3)
    ended = np.argwhere(batch.done[:-1])
    expected = {(int(t), int(i)) for t, i in ended} | {(batch.n_steps - 1, i) for i in range(batch.num_envs)}
    assert {tuple(map(int, ti)) for ti in batch.final_index} == expected
    assert len(batch.final_obs) == len(expected) and batch.final_obs.dtype == np.uint8
    # where no episode ended, the state reached is the next row's observation: nothing else is stored
    assert batch.final_obs.nbytes < batch.obs.nbytes / 4
    trainer.close()


@pytest.mark.parametrize("algo", ["trpo", "pcpo"])
def test_training_on_pixels_in_small_chunks_is_deterministic(tmp_path, algo):
    def run(name):
        _, run_dir = spacerl.train(ENV_ID, algo=algo, run_dir=tmp_path / name, updates=2, batch_size=600,
                                   chunk_size=37, policy_hidden=[8], h_c=3.0, progress=False)
        return (run_dir / "progress.csv").read_text().splitlines()

    a, b = run("a"), run("b")
    strip = [line.rsplit(",", 3)[0] for line in a]  # timing columns last
    assert strip == [line.rsplit(",", 3)[0] for line in b]
    assert len(a) == 3
