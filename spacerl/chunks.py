"""Passes over a batch in chunks, so that a batch of images fits in memory.

A batch of 10,000 96×96×3 frames is 276 MB as uint8 but 1.1 GB as float32 and several GB of
network activations; every pass of the update (surrogates, Fisher-vector products,
evaluation, critic fits) therefore converts and evaluates ``chunk`` rows at a time.
Observations stay in the sampler's dtype until a chunk is converted.
"""

from __future__ import annotations

import numpy as np
import torch

#: Bytes of float32 observations per chunk when no chunk size is given (32 MB).
CHUNK_BYTES = 32 * 2**20


def default_chunk(obs_shape: tuple[int, ...]) -> int:
    """Rows per chunk for observations of ``obs_shape``: about :data:`CHUNK_BYTES` of float32."""
    row = 4 * int(np.prod(obs_shape, dtype=np.int64))
    return max(64, CHUNK_BYTES // max(row, 1))


def chunk_slices(n: int, chunk: int) -> list[slice]:
    """Consecutive slices of at most ``chunk`` rows covering ``range(n)``."""
    return [slice(i, min(i + chunk, n)) for i in range(0, n, chunk)] or [slice(0, 0)]


def as_float_tensor(obs, device: torch.device | str = "cpu") -> torch.Tensor:
    """Observations (numpy, any dtype, or a tensor) as a float32 tensor on ``device``."""
    if isinstance(obs, torch.Tensor):
        return obs.to(device=device, dtype=torch.float32)
    return torch.as_tensor(np.asarray(obs), device=device).to(torch.float32)
