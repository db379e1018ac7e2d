"""What the traffic environments share: one SUMO simulation per environment, driven by libsumo
(or TraCI), started on the first reset and reset with ``load()``.

libsumo runs **one simulation per process**. The first traffic environment of a process takes
it; a second one alive in the same process at the same time (several copies in one worker,
a serial vector of copies) falls back to TraCI over a socket — correct, much slower
(docs/specification.md §5.7: 14×) — with one warning line. A vector of traffic environments is meant to be a
:class:`~spacerl.envs.subproc.SubprocVecEnv` with one copy per worker, which is what the tasks
use by default.

Exceptions of SUMO inside an episode keep their type (``FatalTraCIError``,
``TraCIException``, named in :data:`RESTART_ON`), so that a worker running the environment is
restarted and its episode replayed. Failures to start SUMO are :class:`SpaceRLError` lines
that say what failed and how to fix it.
"""

from __future__ import annotations

import itertools
import os
import sys
from typing import Any

import gymnasium as gym
import numpy as np

from spacerl.envs.traffic.network import INSTALL_HINT, BuiltNetwork, NetworkSpec, build, find_binary
from spacerl.errors import SpaceRLError

#: exception type names of SUMO's Python bindings that mean "this simulation is dead"
RESTART_ON = ("FatalTraCIError", "TraCIException")

BACKENDS = ("libsumo", "traci")

# TraCI variable ids (traci.constants; the keys of subscription results), here so that importing
# an environment does not import SUMO's bindings
VAR_SPEED, VAR_ROAD_ID, VAR_LANE_INDEX, VAR_LANEPOSITION = 0x40, 0x50, 0x52, 0x56

# the process-wide libsumo simulation: (pid, id of the environment that owns it)
_libsumo_owner: tuple[int, int] | None = None
_warned_fallback = False
_labels = itertools.count()


def _import_libsumo():
    try:
        import libsumo
    except ImportError as exc:
        raise SpaceRLError(f"libsumo cannot be imported ({exc}): {INSTALL_HINT}; or use sumo='traci'") from None
    return libsumo


def _import_traci():
    try:
        import traci
    except ImportError as exc:
        raise SpaceRLError(f"traci cannot be imported ({exc}): {INSTALL_HINT}") from None
    return traci


class SumoEnv(gym.Env):
    """Base class: a Gymnasium environment over one SUMO simulation of ``network``.

    Subclasses define the spaces, :meth:`_on_reset` (after the simulation is loaded),
    :meth:`_step` and the picture (:meth:`_picture_state`).

    Args:
        sumo: ``"libsumo"`` (default, in-process) or ``"traci"`` (a ``sumo`` process over a
            socket; ``gui=True`` opens ``sumo-gui`` for debugging).
        step_length: SUMO's simulation step in seconds.
        horizon: steps of an episode; the environment truncates there itself (the registered
            tasks also have Gymnasium's time limit at the same step).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, network: NetworkSpec, step_length: float, horizon: int, sumo: str = "libsumo",
                 render_mode: str | None = None, gui: bool = False, extra_args: tuple[str, ...] = ()):
        if sumo not in BACKENDS:
            raise SpaceRLError(f"sumo must be one of {', '.join(BACKENDS)}, got {sumo!r}")
        if render_mode not in (None, "rgb_array"):
            raise SpaceRLError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if int(horizon) < 1:
            raise SpaceRLError(f"horizon must be a positive number of steps, got {horizon}")
        if not isinstance(gui, bool):
            raise SpaceRLError(f"gui must be true or false, got {gui!r}")
        if gui and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or
                                                              os.environ.get("WAYLAND_DISPLAY")):
            raise SpaceRLError("gui=true opens sumo-gui, which needs a display, and none is set (DISPLAY, "
                               "WAYLAND_DISPLAY); run where there is one, or without gui")
        self.render_mode = render_mode
        self.horizon = int(horizon)
        self.step_length = float(step_length)
        self.backend = sumo
        self.gui = bool(gui)
        self._extra_args = tuple(extra_args)
        # fail here, with one line, when SUMO is missing or the network does not build
        if sumo == "libsumo":
            _import_libsumo()
        else:
            _import_traci()
        self._sumo_binary = find_binary("sumo-gui" if gui else "sumo")
        self.net: BuiltNetwork = build(network)
        self.meta = network.meta
        self.sim: Any = None  # the libsumo module or a traci connection
        self._sim_backend: str | None = None
        self._label: str | None = None
        self._pid = os.getpid()
        self._t = 0
        self._canvas = None

    # --- the simulation ---------------------------------------------------------------------
    def _args(self, seed: int) -> list[str]:
        return ["-n", str(self.net.net_file), "-r", str(self.net.route_file),
                "--step-length", f"{self.step_length:g}", "--seed", str(int(seed) % 2**31),
                "--begin", "0", "--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true",
                "--time-to-teleport", "-1", "--collision.action", "remove", *self._extra_args]

    def _take_libsumo(self) -> bool:
        global _libsumo_owner, _warned_fallback
        owner = _libsumo_owner
        if owner is None or owner[0] != os.getpid() or owner[1] == id(self):
            _libsumo_owner = (os.getpid(), id(self))
            return True
        if not _warned_fallback:
            _warned_fallback = True
            print("warning: libsumo runs one simulation per process and another traffic environment holds it; "
                  "this one uses TraCI (slower). Step copies in worker processes (env_workers = copies) instead.",
                  file=sys.stderr, flush=True)
        return False

    def _load(self, seed: int) -> None:
        args = self._args(seed)
        if os.getpid() != self._pid:  # a forked copy of an environment: its simulation is the parent's
            self.sim, self._sim_backend, self._pid = None, None, os.getpid()
        first = self.sim is None
        try:
            if self.sim is None:
                use_libsumo = self.backend == "libsumo" and not self.gui and self._take_libsumo()
                if use_libsumo:
                    libsumo = _import_libsumo()
                    if libsumo.simulation.isLoaded():
                        libsumo.load(args)
                    else:
                        libsumo.start([self._sumo_binary, *args])
                    self.sim, self._sim_backend = libsumo, "libsumo"
                else:
                    traci = _import_traci()
                    self._label = f"spacerl-{os.getpid()}-{next(_labels)}"
                    binary = self._sumo_binary if self.backend == "traci" or self.gui else find_binary("sumo")
                    extra = ["--start", "--quit-on-end"] if self.gui else []
                    from spacerl.procs import dying_with_parent

                    # sumo is killed with this process, even before it has connected
                    traci.start(dying_with_parent([binary, *args, *extra]), label=self._label)
                    self.sim, self._sim_backend = traci.getConnection(self._label), "traci"
            else:
                self.sim.load(args)
        except SpaceRLError:
            raise
        except Exception as exc:
            if not first and type(exc).__name__ in RESTART_ON:
                raise  # a simulation that ran and died: the worker running it is restarted
            self.sim = None
            raise SpaceRLError(f"SUMO failed to start the {self.net.spec.name} network ({type(exc).__name__}: "
                               f"{str(exc).strip() or 'no message'}); check the network in {self.net.net_file.parent} "
                               f"or reinstall SUMO: {INSTALL_HINT}") from None

    def _advance(self) -> None:
        """One SUMO simulation step."""
        self.sim.simulationStep()
        self._loaded_only = False

    def _vehicle_results(self) -> dict:
        """The subscription results of the vehicles (libsumo keeps the previous simulation's
        until the first step after a ``load()``: none then, as no vehicle has entered yet)."""
        if self._loaded_only:
            return {}
        return self.sim.vehicle.getAllSubscriptionResults()

    def close(self) -> None:
        global _libsumo_owner
        if self.sim is not None and os.getpid() == self._pid:
            try:
                self.sim.close()
            except Exception:  # already closed or dead: nothing to release
                pass
            if self._sim_backend == "libsumo" and _libsumo_owner == (os.getpid(), id(self)):
                _libsumo_owner = None
        self.sim = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    # --- gymnasium --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        sumo_seed = int(self.np_random.integers(0, 2**31 - 1))
        self._t = 0
        self._load(sumo_seed)
        self._loaded_only = True
        obs = self._on_reset()
        return obs, {}

    def step(self, action):
        obs, reward, cost, terminated, info = self._step(np.asarray(action, dtype=np.float64))
        self._t += 1
        truncated = self._t >= self.horizon and not terminated
        info["cost"] = float(cost)
        return obs, float(reward), bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._canvas is None:
            from spacerl.envs.traffic.network import read_lane_shapes
            from spacerl.envs.traffic.picture import Canvas

            self._canvas = Canvas(read_lane_shapes(self.net.net_file))
        return self._canvas.draw(**self._picture_state())

    # --- subclasses -------------------------------------------------------------------------
    def _on_reset(self) -> np.ndarray:
        raise NotImplementedError

    def _step(self, action: np.ndarray) -> tuple[np.ndarray, float, float, bool, dict]:
        raise NotImplementedError

    def _picture_state(self) -> dict:
        raise NotImplementedError
