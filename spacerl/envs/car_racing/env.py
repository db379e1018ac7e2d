"""Car-racing (docs/specification.md §5.8): Gymnasium's CarRacing with the paper's actions, reward and cost.

:class:`CarRacingEnv` subclasses :class:`gymnasium.envs.box2d.car_racing.CarRacing`, so the track
generation and the Box2D car are Gymnasium's (the same seed gives the same track and, with the
same actions, the same states). What it changes:

* **Actions.** The paper's 12 combinations steer ∈ {−1, 0, 1} × gas ∈ {0, 1} × brake ∈ {0, 0.2}
  (:data:`ACTIONS`, index ``4·s + 2·g + b`` with s, g, b the positions in those lists).
  ``action_mode="gaussian"`` (default): the action space is ``Box(3)`` (steer, gas, brake) and
  each action is **snapped to the nearest combination** in Euclidean distance, which is the
  nearest value of each coordinate on its own: steer −1 below −0.5, +1 above 0.5, else 0; gas 1
  above 0.5; brake 0.2 above 0.1 (a value exactly on a boundary goes to the smaller one).
  Values outside the box are allowed (a Gaussian policy's samples) and snap to the nearest end.
  ``action_mode="discrete"``: ``Discrete(12)``, the index above. A NaN, a wrong shape or an
  index outside 0..11 raises :class:`gymnasium.error.InvalidAction`.
  ``info["action"]`` is the combination applied.
* **Reward**: +1000/N per new tile (Gymnasium's) and −``step_penalty`` per step (default 1, the
  paper's; Gymnasium's is 0.1). Leaving the playfield ends the episode with −100 (Gymnasium's).
* **Cost** ``info["cost"]``: 1 for a step whose (snapped) brake is applied, else 0.
* **End**: ``end_rule="fraction"`` (default, the spec's "after 95 % of the track"): the episode
  terminates in the step in which at least ``lap_complete_percent`` (0.95) of the tiles have
  been visited. ``end_rule="gymnasium"`` keeps Gymnasium's rule (back on the first tile with more
  than that share visited, or every tile visited). The 1000-step horizon is the registration's
  time limit (``spacerl/CarRacing-v0``).
* **Rendering** of the observation: ``renderer="fast"`` (default) draws Gymnasium's
  ``state_pixels`` picture with :mod:`spacerl.envs.car_racing.render`; ``renderer="gymnasium"``
  keeps Gymnasium's pygame drawing (for checking). ``render_mode="rgb_array"`` gives Gymnasium's
  600×400 picture (videos).
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402
from gymnasium.envs.box2d.car_racing import CarRacing  # noqa: E402
from gymnasium.error import InvalidAction  # noqa: E402

from spacerl.envs.car_racing import render as fast  # noqa: E402

STEERS = (-1.0, 0.0, 1.0)
GASES = (0.0, 1.0)
BRAKES = (0.0, 0.2)
#: the 12 actions (steer, gas, brake); index 4·s + 2·g + b
ACTIONS = np.array([(s, g, b) for s in STEERS for g in GASES for b in BRAKES], dtype=np.float64)
ACTION_MODES = ("gaussian", "discrete")
RENDERERS = ("fast", "gymnasium")
END_RULES = ("fraction", "gymnasium")


def snap_index(action) -> int:
    """The index in :data:`ACTIONS` of the combination nearest a (steer, gas, brake) action."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (3,):
        raise InvalidAction(f"a CarRacing action is (steer, gas, brake), 3 numbers; got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidAction(f"a CarRacing action must be finite numbers; got {a.tolist()}")
    s = 0 if a[0] < -0.5 else (2 if a[0] > 0.5 else 1)
    g = 1 if a[1] > 0.5 else 0
    b = 1 if a[2] > 0.1 else 0
    return 4 * s + 2 * g + b


class CarRacingEnv(CarRacing):
    """Gymnasium's CarRacing with the paper's 12 actions, step penalty, brake cost and a fast renderer."""

    metadata = {**CarRacing.metadata, "render_modes": ["rgb_array", "state_pixels"]}

    def __init__(self, render_mode: str | None = None, action_mode: str = "gaussian", renderer: str = "fast",
                 step_penalty: float = 1.0, lap_complete_percent: float = 0.95, end_rule: str = "fraction",
                 supersample: int = 3, supersample_zoom: int = 6, domain_randomize: bool = False, verbose: bool = False):
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        if renderer not in RENDERERS:
            raise ValueError(f"renderer must be one of {RENDERERS}, got {renderer!r}")
        if end_rule not in END_RULES:
            raise ValueError(f"end_rule must be one of {END_RULES}, got {end_rule!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if not math.isfinite(step_penalty):
            raise ValueError(f"step_penalty must be a finite number, got {step_penalty!r}")
        super().__init__(render_mode=render_mode, verbose=verbose, lap_complete_percent=lap_complete_percent,
                         domain_randomize=domain_randomize, continuous=True)
        self.action_mode = action_mode
        self.renderer = renderer
        self.step_penalty = float(step_penalty)
        self.end_rule = end_rule
        if action_mode == "discrete":
            self.action_space = spaces.Discrete(len(ACTIONS))
        self._fast = fast.Renderer(supersample, supersample_zoom) if renderer == "fast" else None
        self._picture: fast.TrackPicture | None = None
        self._car_arrays = None

    # -- track: the fast renderer's arrays share the tiles' colours --------------------------------
    def _create_track(self):
        ok = super()._create_track()
        if ok:
            self._picture = fast.TrackPicture(self.road_poly, self.bg_color, self.grass_color)
            tiles = iter(self.road)
            tile = next(tiles, None)
            for k, (poly, color) in enumerate(self.road_poly):
                if tile is not None and color is tile.color:
                    view = self._picture.colors[k]
                    tile.color = view  # the contact listener writes the visited colour here, in place
                    self.road_poly[k] = (poly, view)
                    tile = next(tiles, None)
        return ok

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._car_arrays = None
        obs, info = super().reset(seed=seed, options=options)
        return obs, info

    # -- stepping ----------------------------------------------------------------------------------
    def _to_combination(self, action) -> int:
        if self.action_mode == "discrete":
            if isinstance(action, (bool, np.bool_)):
                raise InvalidAction(f"a discrete CarRacing action is an index 0..11, got {action!r}")
            try:
                idx = int(action)
            except (TypeError, ValueError):
                raise InvalidAction(f"a discrete CarRacing action is an index 0..11, got {action!r}") from None
            if idx != np.asarray(action).item() or not 0 <= idx < len(ACTIONS):
                raise InvalidAction(f"a discrete CarRacing action is an index 0..11, got {action!r}")
            return idx
        return snap_index(action)

    def step(self, action):
        if action is None:  # Gymnasium's reset() takes one step without an action
            return super().step(None)
        idx = self._to_combination(action)
        applied = ACTIONS[idx]
        obs, reward, terminated, truncated, info = super().step(applied)
        extra = self.step_penalty - 0.1  # Gymnasium has already subtracted 0.1
        if extra != 0.0:
            self.reward -= extra
            self.prev_reward = self.reward
            if not (info.get("lap_finished") is False and reward == -100):
                reward -= extra
        if self.end_rule == "fraction" and not terminated:
            if self.tile_visited_count >= self.lap_complete_percent * len(self.track):
                terminated = True
                info["lap_finished"] = True
        info["cost"] = float(applied[2] > 0.0)
        info["action"] = applied.copy()
        info["action_index"] = idx
        info["tiles_visited"] = self.tile_visited_count
        info["tiles"] = len(self.track)
        return obs, float(reward), terminated, truncated, info

    # -- rendering ---------------------------------------------------------------------------------
    def _render(self, mode: str):
        if mode == "state_pixels" and self._fast is not None and "t" in self.__dict__:
            return self.fast_state_pixels()
        return super()._render(mode)

    def fast_state_pixels(self) -> np.ndarray:
        """The ``state_pixels`` picture of the current state, drawn by the fast renderer."""
        if self._fast is None:
            self._fast = fast.Renderer()
        if self._car_arrays is None:
            self._car_arrays = fast.car_shapes(self.car)
        return self._fast.draw(self, self._picture, self._car_arrays)

    def gymnasium_state_pixels(self) -> np.ndarray:
        """Gymnasium's own ``state_pixels`` picture of the current state (pygame; slow)."""
        return super()._render("state_pixels")
