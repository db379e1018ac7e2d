"""spacerl: the reference implementation of SPACE and the safe-RL methods it is compared with.

``import spacerl`` registers the Gymnasium environments ``spacerl/PointCircle-v0`` and
``spacerl/PointGather-v0``; ``spacerl.train(...)`` trains (see :func:`spacerl.api.train`).
"""

from spacerl.envs import register_envs

__version__ = "0.1.0"
__all__ = ["train", "register_envs", "__version__"]

register_envs()


def __getattr__(name):
    if name in ("train", "TrainResult"):
        from spacerl import api

        return getattr(api, name)
    raise AttributeError(f"module 'spacerl' has no attribute {name!r}")
