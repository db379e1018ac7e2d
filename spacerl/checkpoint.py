"""Policy files and training checkpoints, as safetensors: tensors plus a JSON header, no code.

Loading never unpickles anything: a file is parsed as safetensors (a length, a JSON header,
raw tensor bytes), its policy is rebuilt by :func:`spacerl.policies.build_policy` from a
fixed list of kinds, and every tensor is checked against the rebuilt network's shapes.
Writes are atomic (:mod:`spacerl.io`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load as st_load
from safetensors.torch import save as st_save

from spacerl.errors import SpaceRLError
from spacerl.io import atomic_write_bytes
from spacerl.policies import Policy, build_policy

POLICY_FORMAT = "spacerl-policy/1"
CHECKPOINT_FORMAT = "spacerl-checkpoint/1"


def _save(path, tensors: dict[str, torch.Tensor], meta: dict[str, Any]) -> None:
    tensors = {k: v.detach().contiguous().cpu() for k, v in tensors.items()}
    atomic_write_bytes(path, st_save(tensors, metadata={"spacerl": json.dumps(meta, sort_keys=True)}))


def _read(path, expect_format: str | tuple[str, ...]) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    path = Path(path)
    if not path.is_file():
        raise SpaceRLError(f"file not found: {path}")
    data = path.read_bytes()
    try:
        tensors = st_load(data)
        header_len = int.from_bytes(data[:8], "little")
        header = json.loads(data[8:8 + header_len])
        meta = json.loads(header.get("__metadata__", {}).get("spacerl", "null"))
    except (SafetensorError, ValueError, UnicodeDecodeError, OverflowError, TypeError, AttributeError) as exc:
        raise SpaceRLError(f"{path} is not a spacerl file (corrupt or not safetensors): {exc}") from None
    expect = (expect_format,) if isinstance(expect_format, str) else expect_format
    if not isinstance(meta, dict) or meta.get("format") not in expect:
        raise SpaceRLError(f"{path} is not a spacerl {' or '.join(expect)} file")
    return tensors, meta


def _prefixed(tensors: dict[str, torch.Tensor], prefix: str) -> dict[str, torch.Tensor]:
    n = len(prefix)
    return {k[n:]: v for k, v in tensors.items() if k.startswith(prefix)}


def load_state(module: torch.nn.Module, state: dict[str, torch.Tensor], what: str) -> None:
    """``module.load_state_dict`` with shape checks turned into clear errors."""
    own = module.state_dict()
    missing = sorted(set(own) - set(state))
    extra = sorted(set(state) - set(own))
    if missing or extra:
        raise SpaceRLError(f"{what} does not match the network: missing {missing[:3]}, unexpected {extra[:3]}")
    for k, v in own.items():
        if tuple(state[k].shape) != tuple(v.shape):
            raise SpaceRLError(f"{what}: tensor {k} has shape {tuple(state[k].shape)}, expected {tuple(v.shape)}")
        if not torch.isfinite(state[k].float()).all():
            raise SpaceRLError(f"{what}: tensor {k} contains NaN or infinite values")
    module.load_state_dict({k: state[k].to(v.dtype) for k, v in own.items()})


def _policy_from(tensors, meta, prefix: str, what: str) -> Policy:
    spec = meta.get("policy_spec")
    if not isinstance(spec, dict):
        raise SpaceRLError(f"{what} has no policy description")
    try:
        policy = build_policy(spec)
    except ValueError as exc:
        raise SpaceRLError(f"{what}: {exc}") from None
    load_state(policy, _prefixed(tensors, prefix), what)
    return policy


# --- policy files (baselines, exported policies) ------------------------------------------


def save_policy(path: str | os.PathLike, policy: Policy, **info: Any) -> None:
    """Write ``policy`` (weights and architecture) and JSON-able ``info`` (task, J_R, J_C, ...)."""
    meta = {"format": POLICY_FORMAT, "policy_spec": policy.spec, "info": info}
    _save(path, {f"policy.{k}": v for k, v in policy.state_dict().items()}, meta)


def load_policy(path: str | os.PathLike) -> tuple[Policy, dict[str, Any]]:
    """Read a policy file or a training checkpoint; returns the policy and its ``info``."""
    tensors, meta = _read(path, (POLICY_FORMAT, CHECKPOINT_FORMAT))
    policy = _policy_from(tensors, meta, "policy.", str(path))
    if meta["format"] == POLICY_FORMAT:
        info = meta.get("info")
    else:
        config = meta.get("config")
        info = {"task": config.get("task")} if isinstance(config, dict) else {}
    return policy, info if isinstance(info, dict) else {}


# --- training checkpoints --------------------------------------------------------------------


def checkpoint_update(path) -> int | None:
    """The update a checkpoint was written after (reads the header only), or None if unreadable."""
    try:
        with open(path, "rb") as f:
            n = int.from_bytes(f.read(8), "little")
            if not 0 < n < 100_000_000:
                return None
            header = json.loads(f.read(n))
        meta = json.loads(header["__metadata__"]["spacerl"])
        update = meta["state"]["update"]
        return update if isinstance(update, int) and meta.get("format") == CHECKPOINT_FORMAT else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _optimizer_tensors(opt: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict]:
    sd = opt.state_dict()
    tensors = {}
    scalars: dict[str, dict[str, Any]] = {}
    for idx, st in sd["state"].items():
        for name, value in st.items():
            if torch.is_tensor(value):
                tensors[f"{idx}.{name}"] = value
            else:
                scalars.setdefault(str(idx), {})[name] = value
    return tensors, {"param_groups": sd["param_groups"], "scalars": scalars}


def _optimizer_state(tensors: dict[str, torch.Tensor], meta: dict) -> dict:
    state: dict[int, dict[str, Any]] = {}
    for key, value in tensors.items():
        idx, name = key.split(".", 1)
        state.setdefault(int(idx), {})[name] = value
    for idx, extra in meta.get("scalars", {}).items():
        state.setdefault(int(idx), {}).update(extra)
    return {"state": state, "param_groups": meta["param_groups"]}


def previous_checkpoint(path) -> Path:
    """Where :func:`save_checkpoint` keeps the checkpoint it replaces (``checkpoint.prev.safetensors``)."""
    path = Path(path)
    return path.with_name(f"{path.stem}.prev{path.suffix}")


def _keep_previous(path: Path) -> None:
    """Make ``path``'s current content the previous checkpoint, atomically (a hard link when possible)."""
    prev = previous_checkpoint(path)
    tmp = prev.with_name(f".{prev.name}.tmp")
    try:
        if tmp.exists():
            tmp.unlink()
        os.link(path, tmp)
        os.replace(tmp, prev)
    except OSError:  # no hard links on this filesystem: copy
        atomic_write_bytes(prev, path.read_bytes())


def save_checkpoint(path, policy: Policy, critic: torch.nn.Module, critic_opt: torch.optim.Optimizer | None,
                    config: dict, state: dict) -> None:
    """The complete state of a run after an update: networks, optimiser, and the loop's ``state``.

    The checkpoint this one replaces is kept as :func:`previous_checkpoint` (the last good state
    should the new file ever be damaged).
    """
    tensors = {f"policy.{k}": v for k, v in policy.state_dict().items()}
    tensors.update({f"critic.{k}": v for k, v in critic.state_dict().items()})
    opt_meta = None
    if critic_opt is not None:
        opt_tensors, opt_meta = _optimizer_tensors(critic_opt)
        tensors.update({f"critic_opt.{k}": v for k, v in opt_tensors.items()})
    meta = {"format": CHECKPOINT_FORMAT, "policy_spec": policy.spec, "critic_spec": getattr(critic, "spec", None),
            "config": config, "state": state, "critic_opt": opt_meta}
    if Path(path).is_file():
        _keep_previous(Path(path))
    _save(path, tensors, meta)


def load_checkpoint(path, policy: Policy, critic: torch.nn.Module,
                    critic_opt: torch.optim.Optimizer | None) -> dict:
    """Restore the networks and optimiser in place from a checkpoint; returns the loop's state."""
    tensors, meta = _read(path, CHECKPOINT_FORMAT)
    if meta.get("policy_spec") != policy.spec:
        raise SpaceRLError(f"{path}: the checkpoint's policy {meta.get('policy_spec')} differs from the run's {policy.spec}")
    load_state(policy, _prefixed(tensors, "policy."), f"{path} (policy)")
    load_state(critic, _prefixed(tensors, "critic."), f"{path} (critic)")
    if critic_opt is not None and meta.get("critic_opt"):
        try:
            critic_opt.load_state_dict(_optimizer_state(_prefixed(tensors, "critic_opt."), meta["critic_opt"]))
        except (KeyError, ValueError, TypeError) as exc:
            raise SpaceRLError(f"{path}: corrupt optimiser state: {exc}") from None
    return meta.get("state")  # read by spacerl.state.RunState.from_dict
