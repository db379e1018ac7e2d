"""Make the shipped baselines of the traffic tasks: heuristic controllers written as policy files.

Each controller is a Gaussian MLP of Table 1's size for its task ((16, 16) for Grid, (50, 25)
for Bottleneck) whose weights implement a rule, with a fixed standard deviation, so that runs,
resumes and experiments name it like any baseline (``--baseline builtin:cost``). The rules are
the fixed controllers of the calibration (docs/traffic.md, issue 23) on the tasks' default
settings:

* **Grid, axis-weighted cycles.** Light i asks to switch once its green is T s old, T = T_main
  on the horizontal main roads and T_side on the vertical side streets: a hidden tanh unit per
  light saturates on t_i − T_side − (T_main − T_side) d_i + 0.5 (t_i the seconds since its
  last change, observation 144 + i; d_i its direction, 148 + i), and the mean action is m times
  its sign. A green of T s keeps the other direction red T + 3 s: T ≤ 4 is free, T ≥ 5 pays.
  ``cost``: (T_main, T_side) = (4, 1), the best cycle of the calibration with J_C = 0;
  ``reward``: (20, 4), the best of all; ``near``: (4, 1) with a less decided mean (m = 2
  against σ = 1), so that some late switches make J_C small but not zero (h_C = 0).
* **Bottleneck, AV speed limits.** For each controlled lane-half, the AVs there slow down
  (mean action −m) when the AVs observed on a third of the lane that overlaps it (AV mean
  speeds, observations 105 + …, × 50 m/s) are faster than v_lim, and speed up (+m) otherwise;
  a third without an AV does not vote (its observed speed is 0). (A first try averaged the
  two thirds, which halves the speed of an AV alone over a half: limits of 16, 18 and 22 m/s
  then gave identical episodes.) ``cost``: v_lim = 18 m/s, ``near``: 22 m/s, ``reward``: 24
  m/s, above the 23 m/s cap, i.e. every AV at the cap, driving like the humans (chosen from a
  probe of 14–22 m/s on 10 episodes, docs/baselines.md).

σ is each baseline's own choice (the paper gives none): 1, the initial policy's, with a mean
of 5 (Grid) or 2 (Bottleneck) that keeps the rule's decisions: J_D against the initial policy
(Σ_t KL(π⁰ ‖ π_B), docs/baselines.md) grows with 1/σ², and the first version's σ = 0.05 gave
it in the millions.

Usage: ``python scripts/make_traffic_baselines.py [--episodes 50] [--tasks Grid,Bottleneck]``;
each file records its rule and its J_R (discounted, Table 1's γ) and J_C measured by
:func:`spacerl.evaluate.evaluate` on fresh episodes (seed 1), as ``spacerl baseline info``
shows; then ``spacerl baseline divergence FILE --write`` adds its J_D.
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

GRID_SINCE, GRID_DIRECTION = 144, 148  # observation indices of light 0's seconds since its last change, direction
GRID_KINDS = {"cost": dict(T_main=4, T_side=1, m=5.0, sigma=1.0), "reward": dict(T_main=20, T_side=4, m=5.0, sigma=1.0),
              "near": dict(T_main=4, T_side=1, m=2.0, sigma=1.0)}

BN_AV_SPEED = 105  # start of the AV mean-speed block (× 50 m/s) in the bottleneck observation
BN_OBS_OFFSET = {"2": 4, "3": 16, "4": 28}  # edges' offsets in the 35 lane-segments (3 segments each)
BN_LANES = {"2": 4, "3": 4, "4": 2}
BN_KINDS = {"cost": dict(v_lim=18.0, m=2.0, sigma=1.0), "near": dict(v_lim=22.0, m=2.0, sigma=1.0),
            "reward": dict(v_lim=24.0, m=2.0, sigma=1.0)}


def _zero(policy: GaussianMLPPolicy, log_std: float) -> list[torch.nn.Linear]:
    layers = [m for m in policy.mean_net if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        for lin in layers:
            lin.weight.zero_()
            lin.bias.zero_()
        policy.log_std.fill_(log_std)
    return layers


def grid_policy(T_main: float, T_side: float, m: float, sigma: float) -> GaussianMLPPolicy:
    """Switch light i once its green is ``T_main`` s old (horizontal) or ``T_side`` s (vertical):
    mean ≈ m · sign(t_i − T(d_i) + 0.5)."""
    preset = TABLE1["Grid"]
    log_std = float(torch.log(torch.tensor(sigma)))
    policy = GaussianMLPPolicy(156, 4, hidden=preset.policy_hidden, init_log_std=log_std)
    l1, l2, l3 = _zero(policy, log_std)
    with torch.no_grad():
        for i in range(4):
            l1.weight[i, GRID_SINCE + i] = 10.0
            l1.weight[i, GRID_DIRECTION + i] = -10.0 * (T_main - T_side)
            l1.bias[i] = -10.0 * (T_side - 0.5)
            l2.weight[i, i] = 3.0  # tanh(3 · ±1) = ±0.995
            l3.weight[i, i] = m / float(torch.tanh(torch.tensor(3.0)))
    return policy


def bottleneck_policy(v_lim: float, m: float, sigma: float) -> GaussianMLPPolicy:
    """AVs on each controlled lane-half slow down when an AV observed over it is faster than
    ``v_lim`` m/s and speed up otherwise.

    Layer 1: per lane and observed third k, u_k = tanh(2 (s_k − v_lim)), s_k the AVs' mean speed
    there (0 when none: u_k ≈ −1, "not too fast"). Layer 2: per lane-half j over thirds (a, b),
    tanh(3 (−1 − u_a − u_b)) ≈ +1 when neither is too fast, −1 when one is. Output: m times it.
    """
    preset = TABLE1["Bottleneck"]
    log_std = float(torch.log(torch.tensor(sigma)))
    policy = GaussianMLPPolicy(141, 20, hidden=preset.policy_hidden, init_log_std=log_std)
    l1, l2, l3 = _zero(policy, log_std)
    gain = 2.0  # per m/s of speed error
    with torch.no_grad():
        unit, j = {}, 0
        for edge in ("2", "3", "4"):
            for third in range(3):
                for lane in range(BN_LANES[edge]):
                    k = len(unit)
                    unit[edge, third, lane] = k
                    l1.weight[k, BN_AV_SPEED + BN_OBS_OFFSET[edge] + third * BN_LANES[edge] + lane] = gain * 50.0
                    l1.bias[k] = -gain * v_lim
        assert len(unit) == 30
        for edge in ("2", "3", "4"):
            for thirds in ((0, 1), (1, 2)):  # the control halves overlap these thirds
                for lane in range(BN_LANES[edge]):
                    for q in thirds:
                        l2.weight[j, unit[edge, q, lane]] = -3.0
                    l2.bias[j] = -3.0
                    l3.weight[j, j] = m / float(torch.tanh(torch.tensor(3.0)))
                    j += 1
        assert j == 20
    return policy


def rule_text(task: str, kind: str) -> str:
    if task == "Grid":
        p = GRID_KINDS[kind]
        return (f"axis-weighted cycle: switch when the green is {p['T_main']} s old on the main roads, "
                f"{p['T_side']} s on the side streets (mean ±{p['m']:g}, std {p['sigma']:g})")
    p = BN_KINDS[kind]
    cap = " (above the 23 m/s cap: every AV is sped up to the cap and drives like the humans)" if p["v_lim"] > 23 else ""
    return (f"AV speed limit {p['v_lim']:g} m/s{cap} (bang-bang on the observed AV speeds, mean ±{p['m']:g}, "
            f"std {p['sigma']:g})")


def policy_for(task: str, kind: str, **override) -> GaussianMLPPolicy:
    if task == "Grid":
        return grid_policy(**{**GRID_KINDS[kind], **override})
    return bottleneck_policy(**{**BN_KINDS[kind], **override})


def make(task: str, kind: str, episodes: int, seed: int = 1) -> dict:
    policy = policy_for(task, kind)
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
