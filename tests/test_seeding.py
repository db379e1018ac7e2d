"""spacerl.envs.seeding: numpy's SeedSequence, PCG64 seeding and per-episode generators, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils import seeding

from spacerl.envs.seeding import EpisodeDraws, episode_seeds, pcg64_state, pcg64_states, seed_sequence_state, seed_words
from spacerl.envs.vector import episode_seed

# edge values of the entropy words: zero, one word, two words, three (above 2⁶⁴)
EDGES = [0, 1, 2**31, 2**32 - 1, 2**32, 2**32 + 1, 2**63 - 1, 2**64 - 1, 2**64, 2**70 + 12345]


def _seeds(n: int) -> list[int]:
    rng = np.random.default_rng(2026)
    return EDGES + [int(s) for s in rng.integers(0, 2**63 - 1, n)] + [int(s) for s in rng.integers(0, 2**20, n)]


def test_seed_words_are_numpys_entropy_words():
    assert seed_words(0).tolist() == [0]
    assert seed_words(2**32 + 7).tolist() == [7, 1]
    assert seed_words(5, 0, 2**33).tolist() == [5, 0, 0, 2]
    with pytest.raises(ValueError, match="non-negative"):
        seed_words(-1)


def test_the_hash_is_seedsequence_generate_state():
    for s in _seeds(300):
        for n_words in (1, 4):
            assert seed_sequence_state(seed_words(s), n_words) == \
                [int(w) for w in np.random.SeedSequence(s).generate_state(n_words, np.uint64)]
    # more words of entropy than the pool holds (the mixing's last loop): [seed, episode] pairs and longer
    for entropy in ([2**63 - 1, 2**40], [1, 2, 3, 4, 5], [2**64 + 3, 0, 9]):
        assert seed_sequence_state(seed_words(*entropy), 2) == \
            [int(w) for w in np.random.SeedSequence(entropy).generate_state(2, np.uint64)]


def test_pcg64_state_is_numpys():
    for s in _seeds(300):
        state = np.random.PCG64(s).state["state"]
        assert pcg64_state(s) == (state["state"], state["inc"])


def test_pcg64_states_in_one_loop_are_numpys():
    """The compiled loop over many seeds (all below 2⁶⁴), and the scalar path it falls back to above."""
    below = [s for s in _seeds(300) if s < 2**64]
    want = [(st["state"], st["inc"]) for st in (np.random.PCG64(s).state["state"] for s in below)]
    assert pcg64_states(below) == want
    assert pcg64_states(below + [2**70]) == want + [pcg64_state(2**70)]


@pytest.mark.parametrize("above", [False, True], ids=["compiled", "with a seed above 2**64"])
def test_episode_seeds_are_episode_seed(above):
    seeds = [s for s in _seeds(100) if above or s < 2**64]
    rng = np.random.default_rng(1)
    episodes = [0, 1, 2**33] + [int(e) for e in rng.integers(0, 10_000, len(seeds) - 3)]
    assert episode_seeds(seeds, episodes) == [episode_seed(s, e) for s, e in zip(seeds, episodes)]


@pytest.mark.parametrize("above", [False, True], ids=["compiled", "with a seed above 2**64"])
def test_episode_draws_are_the_gymnasium_generators_draws(above):
    seeds = [s for s in _seeds(50) if above or s < 2**64]
    for width in (1, 3, 38):
        got = EpisodeDraws().normals(seeds, np.empty((len(seeds), width)))
        want = np.stack([seeding.np_random(s)[0].standard_normal(width) for s in seeds])
        assert np.array_equal(got, want)
    with pytest.raises(ValueError, match="non-negative"):
        EpisodeDraws().normals([3, -2], np.empty((2, 4)))
    with pytest.raises(ValueError, match="2 seeds for 3 rows"):
        EpisodeDraws().normals([3, 2], np.empty((3, 4)))


@pytest.mark.parametrize("task", ["PointGather", "AntCircle"])
def test_a_vec_envs_resets_equal_the_per_episode_generators(task):
    """Resets through the reusable generator equal those through gymnasium's generator per episode,
    at the first episode and after automatic resets (the objects and the robots' states)."""
    from spacerl.tasks import get_task

    spec = get_task(task)
    env, ref = spec.make_vec(6), spec.make_vec(6)
    seeds = [11, 0, 2**40, 7, 123456789, 5]
    env.reset(seeds)
    ref.reset(seeds)
    ref.task.reset_copies(np.arange(6), [ref._rng(i) for i in range(6)])  # the reference path, same episode 0
    env._episode[:] = ref._episode[:] = [1, 3, 2, 9, 4, 1]
    idx = np.array([0, 2, 3, 5])
    env._reset(idx)
    ref.task.reset_copies(idx, [ref._rng(i) for i in idx])
    assert np.array_equal(env.task.observe(), ref.task.observe())
    assert np.array_equal(env.task.robots.qpos, ref.task.robots.qpos)
    if hasattr(env.task, "objects"):
        assert np.array_equal(env.task.objects, ref.task.objects)
    env.close()
    ref.close()
