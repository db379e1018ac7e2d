"""The training loop's state between updates: :class:`RunState`, written in every checkpoint.

The trainer keeps the counters (``update``, ``env_steps``, ``cumulative_cost``, the previous
update's J_C and J_R, the torch thread count); the algorithms (:mod:`spacerl.algorithms`) keep
what they carry to the next update (h_D for SPACE, λ of the f-/d- variants, the pre-training
phase and J_R(π_B)). A checkpoint stores :meth:`RunState.to_dict`, a JSON object with the
keys the state had when it was an untyped dict, so checkpoints written before and after it
became this class read alike (:meth:`RunState.from_dict`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from spacerl.errors import SpaceRLError


@dataclass
class RunState:
    """What update k+1 needs from the updates before it (see the module docstring)."""

    update: int = 0  # updates done
    env_steps: int = 0  # samples collected so far
    h_d: float = 0.0  # SPACE's divergence threshold h_D^k
    j_c_prev: float | None = None  # J_C and J_R of π^{k−1} (None before the first update)
    j_r_prev: float | None = None
    cumulative_cost: float = 0.0  # the cost of every sample collected so far
    phase: str = ""  # pre-training: "imitate", then "reward"
    baseline_return: float | None = None  # pre-training: J_R(π_B), measured once
    lam: float | None = None  # f-/d- variants: λ of this update's objective (key "lambda")
    torch_threads: int | None = None  # the thread count the run's updates use (kept on resume)
    #: [first update, threads before, threads after] for each resume that changed the count (None: never)
    thread_changes: list | None = None

    def to_dict(self) -> dict[str, Any]:
        """The checkpoint's JSON object (the optional keys only when set)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in _OPTIONAL and value is None:
                continue
            out[_KEYS.get(f.name, f.name)] = value
        return out

    @classmethod
    def from_dict(cls, data: Any, path: Any = "checkpoint") -> "RunState":
        """The state a checkpoint stored (any version); a malformed one is a :class:`SpaceRLError`."""
        if not isinstance(data, dict):
            raise SpaceRLError(f"{path}: the checkpoint has no training state")
        values = {}
        for name, types in _TYPES.items():
            key = _KEYS.get(name, name)
            value = data.get(key)
            if value is None and name in _OPTIONAL:
                continue
            if not isinstance(value, types) or isinstance(value, bool):
                raise SpaceRLError(f"{path}: corrupt training state ({key}={value!r})")
            values[name] = value
        if values["update"] < 0 or values["env_steps"] < 0:
            raise SpaceRLError(f"{path}: corrupt training state (negative counters)")
        threads = data.get("torch_threads")
        # a count that is not a positive integer is ignored (the run decides its own again)
        values["torch_threads"] = threads if isinstance(threads, int) and not isinstance(threads, bool) \
            and threads > 0 else None
        changes = data.get("thread_changes")
        if changes is not None:
            if not (isinstance(changes, list) and all(
                    isinstance(c, list) and len(c) == 3 and all(isinstance(x, int) and not isinstance(x, bool) for x in c)
                    for c in changes)):
                raise SpaceRLError(f"{path}: corrupt training state (thread_changes={changes!r})")
            values["thread_changes"] = changes
        return cls(**values)


#: field → key in a checkpoint, where they differ
_KEYS = {"lam": "lambda"}
#: keys a checkpoint may lack (older ones, or an algorithm without them): left at their default
_OPTIONAL = ("lam", "torch_threads", "thread_changes")
#: the accepted types of each field in a checkpoint
_TYPES = {
    "update": (int,), "env_steps": (int,), "h_d": (int, float), "j_c_prev": (int, float, type(None)),
    "j_r_prev": (int, float, type(None)), "cumulative_cost": (int, float), "phase": (str,),
    "baseline_return": (int, float, type(None)), "lam": (int, float),
}
