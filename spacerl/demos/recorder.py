"""The demonstration recorder (docs/specification.md §5.9): a person drives with the arrow keys.

A pygame window shows the car (Gymnasium's 600×400 picture); every frame, at ``fps`` (50), the
held keys are read with ``pygame.key.get_pressed()``: ↑ gas, ↓ brake 0.2, ← / → steer −1 / +1
(both or neither: 0). Enter restarts the episode (a new track), Esc or closing the window ends
the recording; an episode that ends by itself starts the next one. Every step goes to a
:class:`~spacerl.demos.format.DemoWriter` (source ``"human"``), so a crash loses at most the
last chunk.

The keys come from a :class:`PygameKeys` source, which takes the function that reads the held
keys and the function that fetches events: the tests drive the recorder headless
(``SDL_VIDEODRIVER=dummy``) with a scripted key state and real pygame events posted to the queue.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from spacerl.envs.car_racing.env import snap_index


@dataclass
class KeyState:
    """What the keys say for one frame: held arrows, and whether Enter / Esc were pressed since the last."""

    gas: bool = False
    brake: bool = False
    left: bool = False
    right: bool = False
    restart: bool = False
    quit: bool = False

    def action(self) -> np.ndarray:
        steer = float(self.right) - float(self.left)
        return np.array([steer, 1.0 if self.gas else 0.0, 0.2 if self.brake else 0.0])


class PygameKeys:
    """Keys from pygame: ``get_pressed()`` (held keys, indexable by key code) and ``get_events()``."""

    def __init__(self, get_pressed: Callable | None = None, get_events: Callable | None = None):
        import pygame

        self.pygame = pygame
        self.get_pressed = get_pressed or pygame.key.get_pressed
        self.get_events = get_events or pygame.event.get

    def poll(self) -> KeyState:
        pg = self.pygame
        state = KeyState()
        for event in self.get_events():
            if event.type == pg.QUIT or (event.type == pg.KEYDOWN and event.key == pg.K_ESCAPE):
                state.quit = True
            elif event.type == pg.KEYDOWN and event.key in (pg.K_RETURN, pg.K_KP_ENTER):
                state.restart = True
        keys = self.get_pressed()
        state.gas, state.brake = bool(keys[pg.K_UP]), bool(keys[pg.K_DOWN])
        state.left, state.right = bool(keys[pg.K_LEFT]), bool(keys[pg.K_RIGHT])
        return state


#: SDL video drivers that draw nowhere a person could see
HEADLESS_DRIVERS = ("dummy", "offscreen")


def display_problem(environ=None, platform: str | None = None) -> str | None:
    """Why no window can be shown to a person here, or ``None`` when one can (as far as the
    environment tells: SDL's driver choice, and on Linux DISPLAY / WAYLAND_DISPLAY)."""
    import sys

    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    driver = environ.get("SDL_VIDEODRIVER", "").strip().lower()
    if driver in HEADLESS_DRIVERS:
        return f"SDL_VIDEODRIVER={driver} shows no window"
    if platform.startswith(("linux", "freebsd", "openbsd", "netbsd")) and driver not in ("kmsdrm", "directfb", "fbcon"):
        if not (environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")):
            return "no display is set (DISPLAY and WAYLAND_DISPLAY are empty)"
    return None


def record_human(out, task: str = "CarRacing", seed: int | None = None, fps: int = 50, keys=None,
                 env_kwargs: dict | None = None, chunk_steps: int = 1000, max_steps: int | None = None,
                 scale: float = 1.0, report: Callable[[str], None] | None = print) -> dict:
    """Record a person's driving to the directory ``out``; returns {"steps", "episodes"}.

    ``seed``: the first episode's seed (the next ones count up); ``None`` draws one (recorded in
    the manifest). ``fps``: frames per second (0: as fast as possible). ``keys``: an object with
    ``poll() → KeyState`` (default :class:`PygameKeys`). ``max_steps``: stop after so many steps.
    """
    from spacerl.errors import SpaceRLError

    if keys is None:  # a person at the keys needs a window to see
        why = display_problem()
        if why:
            raise SpaceRLError(f"demo record drives in a window, and {why}; run it on a desktop (or with X "
                               "forwarding), or record a scripted driver with 'spacerl demo script'")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    from spacerl.demos.format import DemoWriter
    from spacerl.tasks import make_env, task_name

    env_kwargs = dict(env_kwargs or {})
    env = make_env(task, render_mode="rgb_array", **env_kwargs)
    if seed is None:
        seed = int(np.random.SeedSequence().generate_state(1)[0])
    pygame.init()
    try:
        frame = None
        obs, _ = env.reset(seed=seed)
        frame = env.render()
        size = (int(frame.shape[1] * scale), int(frame.shape[0] * scale))
        screen = pygame.display.set_mode(size)
        if keys is None and pygame.display.get_driver() in HEADLESS_DRIVERS:
            raise SpaceRLError(f"demo record drives in a window, and SDL opened none (video driver "
                               f"{pygame.display.get_driver()}); run it on a desktop, or record a scripted "
                               "driver with 'spacerl demo script'")
        pygame.display.set_caption("spacerl demo record: arrows drive, Enter restarts, Esc ends")
        keys = keys or PygameKeys()
        clock = pygame.time.Clock()
        writer = DemoWriter(out, task=task_name(task), source="human", obs_shape=env.observation_space.shape,
                            env_kwargs=env_kwargs, chunk_steps=chunk_steps, extra={"fps": fps})
        episode_seed = seed
        writer.start_episode(episode_seed)
        try:
            while max_steps is None or writer.steps < max_steps:
                state = keys.poll()
                if state.quit:
                    break
                if state.restart:
                    episode_seed += 1
                    obs, _ = env.reset(seed=episode_seed)
                    writer.start_episode(episode_seed)
                else:
                    action = state.action()
                    next_obs, reward, terminated, truncated, info = env.step(action)
                    done = terminated or truncated
                    writer.append(obs, snap_index(action), reward, info["cost"], done, terminated)
                    obs = next_obs
                    if done:
                        if report:
                            report(f"episode {writer.episode}: {writer.episode_steps} steps, "
                                   f"{info.get('tiles_visited')}/{info.get('tiles')} tiles")
                        episode_seed += 1
                        obs, _ = env.reset(seed=episode_seed)
                        writer.start_episode(episode_seed)
                frame = env.render()
                surface = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
                if surface.get_size() != size:
                    surface = pygame.transform.scale(surface, size)
                screen.blit(surface, (0, 0))
                pygame.display.flip()
                if fps:
                    clock.tick(fps)
        finally:
            writer.close()
    finally:
        env.close()
        pygame.display.quit()
    return {"steps": writer.steps, "episodes": writer.episode + 1}
