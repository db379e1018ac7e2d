"""The SUMO traffic tasks of docs/specification.md §5.5–§5.7: the traffic-light grid (:class:`GridEnv`,
``spacerl/Grid-v0``) and the bottleneck (:class:`BottleneckEnv`, ``spacerl/Bottleneck-v0``).

Each environment owns one SUMO simulation (libsumo by default, TraCI as an option) built from
plain XML by ``netconvert`` at run time (:mod:`spacerl.envs.traffic.network`); a vector of them
is a set of worker processes (:class:`~spacerl.envs.subproc.SubprocVecEnv`, one copy each),
which is what the tasks use by default. Importing this package does not import SUMO.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "GridEnv": "spacerl.envs.traffic.grid",
    "BottleneckEnv": "spacerl.envs.traffic.bottleneck",
    "SumoEnv": "spacerl.envs.traffic.base",
    "RESTART_ON": "spacerl.envs.traffic.base",
    "grid_network": "spacerl.envs.traffic.network",
    "bottleneck_network": "spacerl.envs.traffic.network",
    "build": "spacerl.envs.traffic.network",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
