"""Per-episode generators without numpy's per-call overhead, equal to numpy's bit for bit.

A batched MuJoCo task starts episode ``j`` of copy ``i`` from
``gymnasium.utils.seeding.np_random(episode_seed(seeds[i], j))`` (:mod:`spacerl.envs.vector`): two
``numpy.random.SeedSequence`` hashes and a new ``PCG64`` and ``Generator`` per episode, 37 µs on
this machine, where a point robot's physics step is about 2 µs per copy. Point gather resets
each of its 667 copies twice per batch, so the generators were half of its sampling (issue 24).

This module computes the same thing with one reusable generator:

* :func:`seed_words` and :func:`_pool` / :func:`_generate` are ``SeedSequence``'s entropy
  assembly, pool mixing and ``generate_state`` (NEP 19's hash; numpy keeps it stable across
  versions, and tests/test_seeding.py checks it against numpy on thousands of seeds);
* :func:`pcg64_state` is what ``PCG64(seed_sequence)`` does with that state: numpy's
  ``pcg64_set_seed``, PCG's ``srandom`` with the 128-bit multiplier;
* :class:`EpisodeDraws` sets a single ``PCG64``'s state to it and draws the normals.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["EpisodeDraws", "episode_seeds", "pcg64_state", "pcg64_states", "seed_words", "seed_sequence_state"]

# NEP 19 / numpy.random.bit_generator: SeedSequence's constants (a pool of 4 uint32 words)
_INIT_A, _MULT_A = 0x43B0D7E5, 0x931E8875
_INIT_B, _MULT_B = 0x8B51F9DD, 0x58F38DED
_MIX_MULT_L, _MIX_MULT_R = 0xCA01F9DD, 0x4973F715
_MASK32 = 0xFFFFFFFF
# PCG64's 128-bit LCG multiplier (PCG_DEFAULT_MULTIPLIER_128)
_PCG_MULT = (2549297995355413924 << 64) + 4865540595714422341
_MASK128 = (1 << 128) - 1


def seed_words(*values: int) -> np.ndarray:
    """The uint32 entropy words of ``SeedSequence(value)`` (one value) or ``SeedSequence([v0, v1, …])``:
    each non-negative int least significant word first (0 is one word), concatenated."""
    words: list[int] = []
    for v in values:
        v = int(v)
        if v < 0:
            raise ValueError(f"a seed must be non-negative, got {v}")
        if v == 0:
            words.append(0)
        while v > 0:
            words.append(v & _MASK32)
            v >>= 32
    return np.array(words, dtype=np.uint64)


# the same as numpy uint64 scalars: numba would promote a uint64 mixed with a plain int to float64
_U_MASK32, _U16 = np.uint64(_MASK32), np.uint64(16)
_U_INIT_A, _U_MULT_A, _U_INIT_B, _U_MULT_B = (np.uint64(c) for c in (_INIT_A, _MULT_A, _INIT_B, _MULT_B))
_U_MIX_L, _U_MIX_R, _U_ZERO = np.uint64(_MIX_MULT_L), np.uint64(_MIX_MULT_R), np.uint64(0)


@nb.njit(cache=True, nogil=True)
def _hashmix(value, h):  # pragma: no cover - compiled
    """(hashed value, next hash constant), both uint32 carried in uint64."""
    value = (value ^ h) & _U_MASK32
    h = (h * _U_MULT_A) & _U_MASK32
    value = (value * h) & _U_MASK32
    return value ^ (value >> _U16), h


@nb.njit(cache=True, nogil=True)
def _mix(x, y):  # pragma: no cover - compiled
    r = (_U_MIX_L * x - _U_MIX_R * y) & _U_MASK32
    return r ^ (r >> _U16)


@nb.njit(cache=True, nogil=True)
def _pool(entropy, n):  # pragma: no cover - compiled
    """``SeedSequence.mix_entropy`` of the first ``n`` words of ``entropy`` into a pool of 4."""
    pool = np.zeros(4, dtype=np.uint64)
    h = _U_INIT_A
    for i in range(4):
        pool[i], h = _hashmix(entropy[i] if i < n else _U_ZERO, h)
    for i_src in range(4):
        for i_dst in range(4):
            if i_src != i_dst:
                v, h = _hashmix(pool[i_src], h)
                pool[i_dst] = _mix(pool[i_dst], v)
    for i_src in range(4, n):
        for i_dst in range(4):
            v, h = _hashmix(entropy[i_src], h)
            pool[i_dst] = _mix(pool[i_dst], v)
    return pool


@nb.njit(cache=True, nogil=True)
def _generate(pool, n_words):  # pragma: no cover - compiled
    """``SeedSequence.generate_state(n_words, np.uint32)`` from the mixed pool."""
    out = np.empty(n_words, dtype=np.uint64)
    h = _U_INIT_B
    for i in range(n_words):
        v = (pool[i % 4] ^ h) & _U_MASK32
        h = (h * _U_MULT_B) & _U_MASK32
        v = (v * h) & _U_MASK32
        out[i] = v ^ (v >> _U16)
    return out


@nb.njit(cache=True, nogil=True)
def _hash_many(seeds, episodes, with_episode, n_words):  # pragma: no cover - compiled
    """``SeedSequence(seed)`` (or ``SeedSequence([seed, episode])``) → ``generate_state(n_words, uint32)``
    for each uint64 seed: the words assembled as :func:`seed_words` does, hashed as :func:`_pool`."""
    out = np.empty((len(seeds), n_words), dtype=np.uint64)
    entropy = np.zeros(4, dtype=np.uint64)
    for i in range(len(seeds)):
        n = 0
        for value in (seeds[i], episodes[i]) if with_episode else (seeds[i], seeds[i]):
            entropy[n] = value & _U_MASK32
            n += 1
            if value >> np.uint64(32):
                entropy[n] = value >> np.uint64(32)
                n += 1
            if not with_episode:
                break
        out[i] = _generate(_pool(entropy, n), n_words)
    return out


def _as_uint64(values) -> np.ndarray | None:
    """``values`` as a uint64 array, or None if one is outside [0, 2⁶⁴) (the scalar path handles those)."""
    ints = [int(v) for v in values]
    if any(v < 0 for v in ints):
        raise ValueError(f"a seed must be non-negative, got {min(ints)}")
    if any(v >= 2**64 for v in ints):
        return None
    return np.array(ints, dtype=np.uint64)


def seed_sequence_state(words: np.ndarray, n_words64: int) -> list[int]:
    """``SeedSequence(entropy).generate_state(n_words64, np.uint64)`` as Python ints, from ``seed_words(entropy…)``."""
    w = _generate(_pool(words, len(words)), 2 * n_words64)
    return [int(w[2 * k]) | (int(w[2 * k + 1]) << 32) for k in range(n_words64)]  # little-endian pairs


def _srandom(initstate: int, initseq: int) -> tuple[int, int]:
    """PCG's ``srandom``: state 0, inc = 2·initseq + 1, a step, + initstate, a step."""
    inc = ((initseq << 1) | 1) & _MASK128
    state = (inc + initstate) & _MASK128  # the first step from state 0 gives inc
    return (state * _PCG_MULT + inc) & _MASK128, inc


def pcg64_state(seed: int) -> tuple[int, int]:
    """``(state, inc)`` of ``numpy.random.PCG64(seed)`` (numpy's ``pcg64_set_seed``: PCG's srandom)."""
    val = seed_sequence_state(seed_words(seed), 4)
    return _srandom((val[0] << 64) | val[1], (val[2] << 64) | val[3])


def episode_seeds(seeds, episodes) -> list[int]:
    """:func:`spacerl.envs.vector.episode_seed` of each (seed, episode) pair: the seed itself for
    episode 0, else ``SeedSequence([seed, episode]).generate_state(1, np.uint64)[0]``."""
    s64, e64 = _as_uint64(seeds), _as_uint64(episodes)
    if s64 is None or e64 is None:
        return [int(s) if int(e) == 0 else seed_sequence_state(seed_words(s, e), 1)[0]
                for s, e in zip(seeds, episodes)]
    w = _hash_many(s64, e64, True, 2)
    hashed = (w[:, 0] | (w[:, 1] << np.uint64(32))).tolist()
    return [int(s) if e == 0 else h for s, e, h in zip(s64.tolist(), e64.tolist(), hashed)]


def pcg64_states(seeds) -> list[tuple[int, int]]:
    """:func:`pcg64_state` of each seed, hashed in one compiled loop."""
    s64 = _as_uint64(seeds)
    if s64 is None:
        return [pcg64_state(s) for s in seeds]
    w = _hash_many(s64, s64, False, 8).tolist()
    return [_srandom(((r[1] << 32 | r[0]) << 64) | (r[3] << 32 | r[2]), ((r[5] << 32 | r[4]) << 64) | (r[7] << 32 | r[6]))
            for r in w]


class EpisodeDraws:
    """Standard normal draws of many episodes' generators, each
    ``gymnasium.utils.seeding.np_random(seed)[0]`` exactly, from one reusable ``PCG64``."""

    def __init__(self) -> None:
        self._bits = np.random.PCG64(0)
        self._gen = np.random.Generator(self._bits)

    def normals(self, seeds, out: np.ndarray) -> np.ndarray:
        """Row ``j`` of ``out`` ← ``np_random(seeds[j])[0].standard_normal(out.shape[1])``."""
        if len(seeds) != len(out):
            raise ValueError(f"{len(seeds)} seeds for {len(out)} rows")
        for row, (state, inc) in zip(out, pcg64_states(seeds)):
            self._bits.state = {"bit_generator": "PCG64", "state": {"state": state, "inc": inc},
                                "has_uint32": 0, "uinteger": 0}
            self._gen.standard_normal(out=row)
        return out
