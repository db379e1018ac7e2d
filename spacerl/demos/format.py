"""The demonstration format (docs/specification.md §5.9): a directory of chunks, never pickle.

A demonstration directory holds

* ``demos.json`` — the manifest: ``format`` (``"spacerl-demos/1"``), ``task``, ``source``
  (``"human"`` or ``"scripted"``), ``env_kwargs``, ``obs_shape``, ``actions`` (the 12
  combinations (steer, gas, brake), so an index means the same thing forever), ``chunk_steps``,
  ``episodes`` (one ``{"episode": k, "seed": s}`` per episode, written when it starts),
  ``chunks`` and ``steps`` (the chunks and steps written so far: a reader can tell that a chunk
  is missing), and free ``extra`` data (the driver's settings, the horizon);
* ``chunk-000000.npz``, ``chunk-000001.npz``, … — consecutive steps, each a compressed
  ``.npz`` (a zip of ``.npy`` arrays, ``numpy.savez_compressed``) with one row per step:

  ========== ============= ====================================================================
  ``obs``     uint8 (n, H, W, C) the observation the action was taken in
  ``action``  uint8 (n,)      index into ``actions`` of the combination applied
  ``reward``  float32 (n,)    the step's reward
  ``cost``    float32 (n,)    the step's cost (1 when the brake was applied)
  ``done``    bool (n,)       the episode ended with this step (terminated or truncated)
  ``terminated`` bool (n,)    it ended by the environment's rule (no bootstrap past it)
  ``episode`` int32 (n,)      the episode number (``episodes`` in the manifest gives its seed)
  ``step``    int32 (n,)      the step's index within its episode
  ========== ============= ====================================================================

Every file is written atomically (a temporary file, then :func:`os.replace`, :mod:`spacerl.io`),
so a crash loses at most the chunk being filled; temporary files (``.chunk-*.tmp``) are ignored
by the reader. An episode cut short (a restart, the end of a recording, a crash) simply stops:
its last row has ``done`` false and no transition leaves it. Reading uses ``allow_pickle=False``
and checks every array's dtype and shape: a damaged file is a :class:`SpaceRLError` naming it,
and so is a missing chunk (a gap in the numbers, or fewer chunks than the manifest counts).
``load_demos(..., skip_damaged=True)`` (``--skip-damaged-chunks``) goes on without them, with one
warning line each.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spacerl.envs.car_racing.env import ACTIONS
from spacerl.errors import SpaceRLError
from spacerl.io import atomic_write_bytes, atomic_write_json

DEMO_FORMAT = "spacerl-demos/1"
MANIFEST = "demos.json"
SOURCES = ("human", "scripted")
CHUNK_RE = re.compile(r"^chunk-(\d{6})\.npz$")
#: column → dtype of a chunk
COLUMNS = {"obs": np.uint8, "action": np.uint8, "reward": np.float32, "cost": np.float32, "done": np.bool_,
           "terminated": np.bool_, "episode": np.int32, "step": np.int32}


def chunk_name(k: int) -> str:
    return f"chunk-{k:06d}.npz"


class DemoWriter:
    """Appends steps to a demonstration directory, one atomic chunk every ``chunk_steps`` steps.

    ``start_episode(seed)`` before an episode's first step; ``append(...)`` each step;
    ``close()`` writes the last, partial chunk. An existing directory with a manifest is not
    overwritten (pick a new directory).
    """

    def __init__(self, out, task: str, source: str, obs_shape, env_kwargs: dict | None = None,
                 chunk_steps: int = 1000, extra: dict | None = None):
        if source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, got {source!r}")
        if chunk_steps < 1:
            raise ValueError("chunk_steps must be positive")
        self.dir = Path(out)
        if (self.dir / MANIFEST).exists() or any(self.dir.glob("chunk-*.npz")):
            raise SpaceRLError(f"{self.dir} already holds demonstrations; write to a new directory")
        self.dir.mkdir(parents=True, exist_ok=True)
        self.manifest = {"format": DEMO_FORMAT, "task": task, "source": source, "env_kwargs": dict(env_kwargs or {}),
                         "obs_shape": [int(x) for x in obs_shape], "actions": ACTIONS.tolist(),
                         "chunk_steps": int(chunk_steps), "episodes": [], "extra": dict(extra or {})}
        self.obs_shape = tuple(int(x) for x in obs_shape)
        self.chunk_steps = int(chunk_steps)
        self._rows: dict[str, list] = {k: [] for k in COLUMNS}
        self._chunk = 0
        self.episode = -1
        self.episode_steps = 0
        self.steps = 0
        atomic_write_json(self.dir / MANIFEST, self.manifest)

    def start_episode(self, seed: int | None) -> int:
        """Begin a new episode (the manifest records its seed); returns its number."""
        self.episode += 1
        self.episode_steps = 0
        self.manifest["episodes"].append({"episode": self.episode, "seed": None if seed is None else int(seed)})
        atomic_write_json(self.dir / MANIFEST, self.manifest)
        return self.episode

    def append(self, obs, action: int, reward: float, cost: float, done: bool, terminated: bool) -> None:
        if self.episode < 0:
            raise RuntimeError("call start_episode() before append()")
        obs = np.asarray(obs)
        if obs.shape != self.obs_shape or obs.dtype != np.uint8:
            raise ValueError(f"observation of shape {obs.shape} {obs.dtype}, expected {self.obs_shape} uint8")
        if not 0 <= int(action) < len(ACTIONS):
            raise ValueError(f"action index {action} outside 0..{len(ACTIONS) - 1}")
        row = {"obs": obs, "action": int(action), "reward": float(reward), "cost": float(cost), "done": bool(done),
               "terminated": bool(terminated), "episode": self.episode, "step": self.episode_steps}
        for k, v in row.items():
            self._rows[k].append(v)
        self.episode_steps += 1
        self.steps += 1
        if len(self._rows["obs"]) >= self.chunk_steps:
            self.flush()

    def flush(self) -> None:
        """Write the rows gathered so far as the next chunk (nothing if there are none)."""
        if not self._rows["obs"]:
            return
        arrays = {k: np.asarray(v, dtype=COLUMNS[k]) for k, v in self._rows.items()}
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        atomic_write_bytes(self.dir / chunk_name(self._chunk), buf.getvalue())
        self._chunk += 1
        self._rows = {k: [] for k in COLUMNS}
        # the chunks written so far: a reader can tell a missing chunk, the last one included
        self.manifest["chunks"], self.manifest["steps"] = self._chunk, self.steps
        atomic_write_json(self.dir / MANIFEST, self.manifest)

    def close(self) -> None:
        self.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@dataclass
class Demos:
    """All steps of a demonstration directory, in order (see the module's table of columns)."""

    manifest: dict
    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    cost: np.ndarray
    done: np.ndarray
    terminated: np.ndarray
    episode: np.ndarray
    step: np.ndarray

    def __len__(self) -> int:
        return len(self.action)

    @property
    def action_values(self) -> np.ndarray:
        """The recorded actions as (steer, gas, brake), float32 (n, 3)."""
        return np.asarray(self.manifest["actions"], dtype=np.float32)[self.action]

    def transitions(self) -> np.ndarray:
        """Rows t whose transition (s_t, a_t, r_t, s_{t+1}) is known: the next row continues the
        episode, or the episode terminated at t (its next state is not needed). Rows that end a
        truncated or cut-short episode are left out (their next observation was not recorded)."""
        n = len(self)
        idx = np.arange(n)
        follows = np.zeros(n, dtype=bool)
        follows[:-1] = (self.episode[1:] == self.episode[:-1]) & (self.step[1:] == self.step[:-1] + 1)
        return idx[(follows & ~self.done) | self.terminated]

    def episode_summary(self) -> list[dict]:
        """Per recorded episode: steps, return, cost, and whether it ended (``done``)."""
        out = []
        for e in np.unique(self.episode):
            m = self.episode == e
            out.append({"episode": int(e), "steps": int(m.sum()), "return": float(self.reward[m].sum()),
                        "cost": float(self.cost[m].sum()), "done": bool(self.done[m][-1])})
        return out


def read_manifest(path) -> dict:
    d = Path(path)
    if not d.exists():
        raise SpaceRLError(f"demonstrations {d}: no such directory")
    if not d.is_dir():
        raise SpaceRLError(f"demonstrations {d}: not a directory (pass the directory that holds {MANIFEST})")
    f = d / MANIFEST
    if not f.is_file():
        raise SpaceRLError(f"{d} holds no demonstrations ({MANIFEST} missing)")
    try:
        m = json.loads(f.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise SpaceRLError(f"{f} is damaged (not JSON): {exc}") from None
    if not isinstance(m, dict) or m.get("format") != DEMO_FORMAT:
        raise SpaceRLError(f"{f} is not a {DEMO_FORMAT} manifest")
    shape = m.get("obs_shape")
    actions = m.get("actions")
    if (m.get("source") not in SOURCES or not isinstance(m.get("task"), str)
            or not isinstance(shape, list) or len(shape) != 3
            or not all(isinstance(x, int) and not isinstance(x, bool) and 0 < x <= 4096 for x in shape)
            or not isinstance(m.get("episodes"), list) or not isinstance(m.get("env_kwargs"), dict)):
        raise SpaceRLError(f"{f} is damaged (task, source, obs_shape, env_kwargs or episodes missing or invalid)")
    try:
        ok = np.asarray(actions, dtype=np.float64).shape == ACTIONS.shape and np.allclose(actions, ACTIONS)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise SpaceRLError(f"{f}: its action set differs from car-racing's 12 combinations")
    return m


def chunk_files(path) -> list[Path]:
    """The directory's chunks in order (temporary files of an interrupted write are not chunks)."""
    files = sorted((p for p in Path(path).iterdir() if CHUNK_RE.match(p.name)), key=lambda p: p.name)
    return files


def _read_chunk(f: Path, obs_shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    try:
        with np.load(f, allow_pickle=False) as z:
            missing = sorted(set(COLUMNS) - set(z.files))
            if missing:
                raise SpaceRLError(f"{f} is damaged: arrays {missing} missing")
            arrays = {k: z[k] for k in COLUMNS}
    except SpaceRLError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise SpaceRLError(f"{f} is damaged (not a readable .npz): {exc}") from None
    n = len(arrays["action"])
    for k, dtype in COLUMNS.items():
        a = arrays[k]
        want = (n, *obs_shape) if k == "obs" else (n,)
        if a.dtype != dtype or a.shape != want:
            raise SpaceRLError(f"{f} is damaged: {k} is {a.dtype} {a.shape}, expected {np.dtype(dtype)} {want}")
    if n and int(arrays["action"].max()) >= len(ACTIONS):
        raise SpaceRLError(f"{f} is damaged: action indices outside 0..{len(ACTIONS) - 1}")
    if not (np.isfinite(arrays["reward"]).all() and np.isfinite(arrays["cost"]).all()):
        raise SpaceRLError(f"{f} is damaged: rewards or costs that are not finite numbers")
    return arrays


def skip_hint(n: int = 1, move: bool = True) -> str:
    """What a damaged or missing chunk's error says to go on without it (``n``: how many;
    ``move``: the file is there and can be moved away)."""
    it = "it" if n == 1 else "them"
    return (f"to go on without {it}, pass --skip-damaged-chunks (load_demos(..., skip_damaged=True))"
            + (f", or move {it} out of the directory" if move else ""))


def _missing_chunks(d: Path, files: list[Path], manifest: dict) -> list[str]:
    """Names of the chunks that should be in ``d`` and are not (gaps, and missing last ones)."""
    have = {int(CHUNK_RE.match(f.name).group(1)) for f in files}
    count = manifest.get("chunks")
    expected = count if isinstance(count, int) and not isinstance(count, bool) and count >= 0 else 0
    expected = max(expected, max(have, default=-1) + 1)
    return [chunk_name(k) for k in range(expected) if k not in have]


def load_demos(path, *dirs, skip_damaged: bool = False, report=None) -> Demos:
    """Read one or more demonstration directories (same task and observation shape) into memory.

    Missing, empty or damaged demonstrations are :class:`SpaceRLError`\\ s naming the file; a
    missing chunk too. ``skip_damaged``: leave damaged and missing chunks out instead, one
    warning each through ``report`` (default: stderr). Episode numbers of later directories are
    shifted so that they stay distinct.
    """
    import sys

    if report is None:
        def report(line):
            print(line, file=sys.stderr, flush=True)
    manifests, parts = [], []
    offset = 0
    for d in (path, *dirs):
        m = read_manifest(d)
        if manifests and (m["task"], m["obs_shape"]) != (manifests[0]["task"], manifests[0]["obs_shape"]):
            raise SpaceRLError(f"{d}: task {m['task']} {m['obs_shape']} differs from {manifests[0]['task']} "
                               f"{manifests[0]['obs_shape']} of {path}")
        files = chunk_files(d)
        missing = _missing_chunks(Path(d), files, m)
        if missing:
            what = (f"{Path(d) / missing[0]} is missing" if len(missing) == 1 else
                    f"{len(missing)} chunks of {d} are missing ({', '.join(missing)})")
            steps = f" of {m['steps']:,} steps" if isinstance(m.get("steps"), int) else ""
            if not skip_damaged:
                raise SpaceRLError(f"{what} (the manifest counts {max(m.get('chunks') or 0, len(files) + len(missing))} "
                                   f"chunks{steps}); {skip_hint(len(missing), move=False)}")
            report(f"warning: {what}; going on without {'them' if len(missing) > 1 else 'it'}")
        if not files:
            raise SpaceRLError(f"{d} holds no recorded steps (no chunk-*.npz)")
        shape = tuple(m["obs_shape"])
        used = 0
        for f in files:
            try:
                a = _read_chunk(f, shape)
            except SpaceRLError as exc:
                if not skip_damaged:
                    raise SpaceRLError(f"{exc}; {skip_hint()}") from None
                report(f"warning: {exc}; skipped")
                continue
            a["episode"] = a["episode"] + offset
            parts.append(a)
            used += 1
        if not used:
            raise SpaceRLError(f"{d}: none of its chunks can be read")
        offset = int(max(p["episode"].max(initial=-1) for p in parts)) + 1
        manifests.append(m)
    arrays = {k: np.concatenate([p[k] for p in parts]) for k in COLUMNS}
    if len(arrays["action"]) == 0:
        raise SpaceRLError(f"{path} holds no recorded steps (its chunks are empty)")
    manifest = dict(manifests[0])
    if len(manifests) > 1:
        manifest["sources"] = [m["source"] for m in manifests]
    return Demos(manifest=manifest, **arrays)
