"""Car-racing from pixels (docs/specification.md §5.8): :class:`CarRacingEnv` and its fast renderer."""

from spacerl.envs.car_racing.env import ACTIONS, CarRacingEnv, snap_index

__all__ = ["ACTIONS", "CarRacingEnv", "snap_index"]
