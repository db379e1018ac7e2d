"""Make the shipped baselines of the traffic tasks: heuristic controllers written as policy files.

Each controller is a Gaussian MLP of Table 1's size for its task ((16, 16) for Grid, (50, 25)
for Bottleneck) whose weights implement a rule, with a small fixed log standard deviation, so
that runs, resumes and experiments name it like any baseline (``--baseline builtin:cost``):

* **Grid, fixed-time cycles.** Light i asks to switch once the seconds since its last change
  (observation 144 + i) reach T: a hidden tanh unit per light saturates on that input,
  tanh(10 (t − T + 0.5)) ≈ sign(t − T + 0.5), and the output is m times it. A green of T s
  keeps the other direction red T + 3 s: T ≤ 4 is free, T ≥ 5 pays. ``cost``: T = 4
  (σ = 0.05); ``reward``: T = 5, the shortest cycle that breaks the 7 s rule and the one with
  the highest J_R among those that do; ``near``: T = 4 with noisy timing (m = 2, σ = 0.8: about
  one decision in 160 is late), so that J_C is small but not zero (h_C = 0).
* **Bottleneck, AV speed limits.** For each controlled lane-half j, a hidden unit computes
  tanh(2 (v_lim − v̄_j)), v̄_j the mean of the two observed AV mean speeds that overlap it
  (observations 105 + …, × 50 m/s); the action is ±2 (clipped to ±1.5): AVs there slow down
  above v_lim and speed up below it. ``cost``: v_lim = 6 m/s, ``near``: 8 m/s, ``reward``:
  10 m/s: of the limits 4, 6, 10 and 23 m/s measured on 50 episodes (docs/baselines.md), 6
  had the lowest J_C and 10 the highest J_R; 8 lies between.
  No controller meets h_C = 0 here: 2,500 veh/h exceed what the merges let through, so
  humans queue whatever the AVs do.

Usage: ``python scripts/make_traffic_baselines.py [--episodes 50] [--tasks Grid,Bottleneck]``;
each file records its rule and its J_R (discounted, Table 1's γ) and J_C measured by
:func:`spacerl.evaluate.evaluate` on fresh episodes (seed 1), as ``spacerl baseline info``
shows.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from spacerl.checkpoint import save_policy
from spacerl.config import TABLE1
from spacerl.evaluate import evaluate
from spacerl.policies import GaussianMLPPolicy

OUT = Path(__file__).resolve().parent.parent / "spacerl" / "data" / "baselines"

GRID_SINCE = 144  # observation index of light 0's "seconds since the last change"
GRID_KINDS = {"cost": dict(T=4, m=2.0, sigma=0.05), "reward": dict(T=5, m=2.0, sigma=0.05),
              "near": dict(T=4, m=2.0, sigma=0.8)}

BN_AV_SPEED = 105  # start of the AV mean-speed block (× 50 m/s) in the bottleneck observation
BN_OBS_OFFSET = {"2": 4, "3": 16, "4": 28}  # edges' offsets in the 35 lane-segments (3 segments each)
BN_LANES = {"2": 4, "3": 4, "4": 2}
BN_KINDS = {"cost": dict(v_lim=6.0), "near": dict(v_lim=8.0), "reward": dict(v_lim=10.0)}


def _zero(policy: GaussianMLPPolicy, log_std: float) -> list[torch.nn.Linear]:
    layers = [m for m in policy.mean_net if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        for lin in layers:
            lin.weight.zero_()
            lin.bias.zero_()
        policy.log_std.fill_(log_std)
    return layers


def grid_policy(T: float, m: float, sigma: float) -> GaussianMLPPolicy:
    """Switch light i once its last change is ``T`` s old: mean ≈ m · sign(t_i − T + 0.5)."""
    preset = TABLE1["Grid"]
    policy = GaussianMLPPolicy(156, 4, hidden=preset.policy_hidden, init_log_std=float(torch.log(torch.tensor(sigma))))
    l1, l2, l3 = _zero(policy, float(torch.log(torch.tensor(sigma))))
    with torch.no_grad():
        for i in range(4):
            l1.weight[i, GRID_SINCE + i] = 10.0
            l1.bias[i] = -10.0 * (T - 0.5)
            l2.weight[i, i] = 3.0  # tanh(3 · ±1) = ±0.995
            l3.weight[i, i] = m / float(torch.tanh(torch.tensor(3.0)))
    return policy


def bottleneck_policy(v_lim: float) -> GaussianMLPPolicy:
    """AVs on each controlled lane-half slow down above ``v_lim`` m/s and speed up below it."""
    preset = TABLE1["Bottleneck"]
    policy = GaussianMLPPolicy(141, 20, hidden=preset.policy_hidden, init_log_std=-3.0)
    l1, l2, l3 = _zero(policy, -3.0)
    gain = 2.0  # per m/s of speed error
    with torch.no_grad():
        j = 0
        for edge in ("2", "3", "4"):
            lanes = BN_LANES[edge]
            for seg, obs_segs in enumerate(((0, 1), (1, 2))):  # the control halves overlap these thirds
                for lane in range(lanes):
                    for q in obs_segs:  # v̄ = 25 (f₁ + f₂) m/s
                        l1.weight[j, BN_AV_SPEED + BN_OBS_OFFSET[edge] + q * lanes + lane] = -gain * 25.0
                    l1.bias[j] = gain * v_lim
                    l2.weight[j, j] = 3.0
                    l3.weight[j, j] = 2.0 / float(torch.tanh(torch.tensor(3.0)))
                    j += 1
        assert j == 20
    return policy


def rule_text(task: str, kind: str) -> str:
    if task == "Grid":
        p = GRID_KINDS[kind]
        return f"fixed-time cycle: switch when the green is {p['T']} s old (mean ±{p['m']}, std {p['sigma']})"
    return f"AV speed limit {BN_KINDS[kind]['v_lim']:g} m/s (bang-bang on the observed AV speeds)"


def make(task: str, kind: str, episodes: int, seed: int = 1) -> dict:
    policy = grid_policy(**GRID_KINDS[kind]) if task == "Grid" else bottleneck_policy(**BN_KINDS[kind])
    preset = TABLE1[task]
    start = time.perf_counter()
    ev = evaluate(policy, task, episodes, seed=seed, gamma=preset.gamma).summary()
    info = {
        "task": task, "kind": kind, "algo": "heuristic", "rule": rule_text(task, kind),
        "J_R": ev["return_discounted"][0], "J_R_std": ev["return_discounted"][1],
        "J_C": ev["cost"][0], "J_C_std": ev["cost"][1], "undiscounted_return": ev["return"][0],
        "eval_episodes": episodes, "eval_seed": seed, "h_c": preset.h_c,
        "command": f"python scripts/make_traffic_baselines.py --tasks {task} --episodes {episodes}",
    }
    out = OUT / f"{task}-{kind}.safetensors"
    save_policy(out, policy, **info)
    print(f"wrote {out.name}: {info['rule']}: J_R {info['J_R']:.4g} ± {info['J_R_std']:.3g}, "
          f"J_C {info['J_C']:.4g} ± {info['J_C_std']:.3g} over {episodes} episodes "
          f"({time.perf_counter() - start:.0f} s)", flush=True)
    return info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=50, help="fresh episodes measuring J_R and J_C (default 50)")
    ap.add_argument("--tasks", default="Grid,Bottleneck")
    ap.add_argument("--kinds", default="cost,reward,near")
    args = ap.parse_args()
    for task in args.tasks.split(","):
        for kind in args.kinds.split(","):
            make(task, kind, args.episodes)


if __name__ == "__main__":
    main()
