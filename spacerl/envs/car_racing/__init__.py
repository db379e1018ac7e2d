"""Car-racing from pixels (SPEC §5 "Car-racing (CR)"): :class:`CarRacingEnv` and its fast renderer."""

from spacerl.envs.car_racing.env import ACTIONS, CarRacingEnv, snap_index

__all__ = ["ACTIONS", "CarRacingEnv", "snap_index"]
