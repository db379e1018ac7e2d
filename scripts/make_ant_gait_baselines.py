"""Make AntCircle's shipped baselines (cost, reward, near): hand-made gaits distilled into a Gaussian
MLP of Table 1's size (issue 26).

No learner walks the rllab ant at the study budget (results/RESULTS.md: PCPO and TRPO earn J_R
within 1 of 0 in 300–470 updates at Table 1's δ and at 0.08; 16 after 1,000 updates at 10⁻²), and
the baselines trained the same way stood still (J_R ≈ 0; ``builtin:cost-v1``, ``reward-v1``,
``near-v1``, kept for the results made with them). This script builds them from controllers
instead, as the traffic tasks' baselines are built (scripts/make_traffic_baselines.py):

1. **The gait**: open-loop sinusoidal torques, τ_j(t) = b_j + T_j sin(ω t + φ_j) on the eight
   joints (the action is the raw torque, ±150). The constants below were found by an exploratory
   search on 2026-12-18 (random search over open-loop gaits, 64 candidates × 2 episodes per
   round, keeping the farthest-walking one that never fell), not reproduced by this script. Alone
   it walks 17.1 ± 2.7 m in an episode (10 s) at about 108° from the torso's x axis, in
   64 of 64 episodes without a fall.
2. **Steering**: every step, a direction field gives the direction to walk; the heading error e
   (the torso's yaw plus the gait's direction against it) gives u = clip(k_u e − k_d ω_z, −1, 1),
   and the gait's 24 constants move by u·Δ. ``reward`` follows the circle's counter-clockwise
   tangent bent towards radius 5 (:func:`circle_field`); ``cost`` and ``near`` walk up the line
   x = 0 and left along the top of the circle (:func:`strip_field`) and stop (zero torque) once
   x predicted 0.5 s ahead leaves ±``X_STOP``. The two Δs and their gains come from cross-entropy
   searches (also exploratory: on the circle's discounted return, and on how far up the line the
   stopping walker gets).
3. **Distillation**: the controller's (observation, torque) pairs on 3 × 64 episodes (one with
   its own actions, two with Gaussian noise of 10 and 25 added to them, so that the data covers
   states beside its path) fitted by a (64, 32) tanh MLP, Table 1's policy for the ant, with
   Adam on the squared error (seeded, so the file is reproducible on one machine). The gait is open
   loop in time, but the joints' angles and velocities carry its phase, so the MLP, a function of
   the observation alone, walks as well as the controller.
4. **The standard deviation** is each baseline's own choice (the paper gives none): ``SIGMA``.
   J_D against the initial policy (σ = 150) grows with 1/σ².

Each file records its J_R and J_C on fresh episodes (seed 1) with actions sampled at its σ, and
how many of them ended in a fall; then ``spacerl baseline divergence FILE --task AntCircle
--write`` adds its J_D (docs/baselines.md has the numbers).

Usage: ``python scripts/make_ant_gait_baselines.py [--kinds reward,cost,near] [--episodes 200] [--out DIR]``
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import torch

from spacerl.checkpoint import save_policy
from spacerl.config import TABLE1
from spacerl.envs.mujoco.ant import AntCircleVecEnv
from spacerl.evaluate import evaluate
from spacerl.policies import GaussianMLPPolicy

OUT = Path(__file__).resolve().parent.parent / "spacerl" / "data" / "baselines"
TORQUE = 150.0  # the motors' ctrlrange
DT = 0.02  # the ant's timestep

# the gait (step 1): amplitudes T, phases φ, biases b of the eight joints (hip_1, ankle_1, …), ω in rad/s
GAIT_T = np.array([0.0, 137.476, 38.474, 32.18, 45.775, 150.0, 64.631, 122.932])
GAIT_PHI = np.array([-2.566, 3.6815, 2.7498, -2.5247, 3.2956, -2.5027, -2.0406, 2.2904])
GAIT_BIAS = np.array([-62.328, -14.492, -45.622, -31.427, -59.855, -30.997, -51.185, -48.928])
GAIT_OMEGA = 18.91866836275158
GAIT_DIRECTION = math.radians(108.0)  # direction of travel against the torso's x axis
# steering (step 2): the change of (T, φ, b) per unit of u, and the gains on the heading error and yaw rate
STEER_DELTA = np.array([45.6898, 26.9182, -68.8441, 50.2942, 40.6245, 5.9584, 9.0315, 9.7734,
                        -0.0476, -0.1398, -0.5484, -0.5042, -0.0114, 0.1437, 0.2363, 0.2992,
                        -25.612, -17.3189, -9.3189, -0.3266, 15.7475, 31.3657, -22.2819, 3.893])
STEER_KU, STEER_KD = 1.8415, 0.1906
# the strip walker's steering (cost, near): Δ and gains from a second search, on holding the line x = 0
LINE_DELTA = np.array([76.5214, 48.8543, -74.8031, 61.6334, 57.6073, 17.5336, -4.2656, 38.5562,
                       -0.4956, 0.3753, -0.6566, -1.0331, 0.1916, 0.1969, 0.5821, 0.6374,
                       -54.7384, 18.2695, -17.3952, -11.2874, 27.8663, 28.4151, -16.2834, 2.0939])
LINE_KU, LINE_KD = 3.10498, 0.37926
STRIP_TURN_Y = 4.2  # where the strip walker turns left along the top of the circle
STOP_LOOKAHEAD = 0.5  # s: it stops (zero torque) once x + 0.5 s · v_x leaves ±x_stop
#: x_stop of each kind (cost: well inside |x| ≤ 1; near: where the occasional coast past x = ±1 makes J_C ≈ h_C)
X_STOP = {"cost": 0.45, "near": 0.65}
#: the standard deviation of each kind (the baseline's own choice): the walker keeps walking under
#: noise of 15; a stopped ant jiggled by it drifts out of the strip, so the strip walkers have 5
SIGMA = {"reward": 15.0, "cost": 5.0, "near": 5.0}


def yaw(quat: np.ndarray) -> np.ndarray:
    """The torso's yaw from its quaternion (w, x, y, z), as :meth:`spacerl.envs.mujoco.ant.AntRobots.heading`."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.arctan2(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z)


def circle_field(xy: np.ndarray, radius: float = 5.0) -> np.ndarray:
    """The direction to walk at each position: the counter-clockwise tangent of the circle through
    it, bent outwards inside radius 5 and inwards outside (at most 63°, reached 1 m away)."""
    r = np.linalg.norm(xy, axis=1, keepdims=True) + 1e-9
    n = xy / r
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    v = t - 2.0 * np.clip(r / radius - 1.0, -1.0, 1.0) * n
    return np.arctan2(v[:, 1], v[:, 0])


def strip_field(xy: np.ndarray) -> np.ndarray:
    """The strip walker's direction: up the line x = 0, then left along the top from y = 4.2
    (where the circle's tangent, −x, pays most), blended over 0.2 m."""
    x, y = xy[:, 0], xy[:, 1]
    up = np.arctan2(1.0, -x)
    left = np.arctan2(-(y - STRIP_TURN_Y - 0.3), -1.0)
    w = 1.0 / (1.0 + np.exp(-(y - STRIP_TURN_Y) / 0.2))
    return np.angle((1.0 - w) * np.exp(1j * up) + w * np.exp(1j * left))


def steered_gait(obs: np.ndarray, t: int, direction: np.ndarray, delta: np.ndarray, ku: float, kd: float) -> np.ndarray:
    """The gait's torques at step ``t``, its constants bent by u·Δ towards ``direction`` (rad)."""
    heading = yaw(obs[:, 3:7]) + GAIT_DIRECTION
    err = (direction - heading + np.pi) % (2.0 * np.pi) - np.pi
    u = np.clip(ku * err - kd * obs[:, 20], -1.0, 1.0)[:, None]  # qvel[5]: the torso's yaw rate
    amp = np.clip(GAIT_T + u * delta[:8], 0.0, TORQUE)
    phase = GAIT_PHI + u * delta[8:16]
    bias = GAIT_BIAS + u * delta[16:]
    return np.clip(bias + amp * np.sin(GAIT_OMEGA * t * DT + phase), -TORQUE, TORQUE)


def controller(obs: np.ndarray, t: int, kind: str = "reward") -> np.ndarray:
    """The torques of ``kind``'s controller for a batch of AntCircle observations at step ``t``:
    ``reward`` walks the circle; ``cost`` and ``near`` walk up the strip and along the top of the
    circle and stop (zero torque) once x predicted 0.5 s ahead (qvel[0] the torso's x velocity)
    leaves ±x_stop — the ant coasts up to half a metre after its last stride."""
    if kind == "reward":
        return steered_gait(obs, t, circle_field(obs[:, -3:-1]), STEER_DELTA, STEER_KU, STEER_KD)
    walk = steered_gait(obs, t, strip_field(obs[:, -3:-1]), LINE_DELTA, LINE_KU, LINE_KD)
    ahead = obs[:, -3] + STOP_LOOKAHEAD * obs[:, 15]
    return walk / (1.0 + np.exp((np.abs(ahead) - X_STOP[kind]) / 0.03))[:, None]


def demonstrations(kind: str, copies: int = 64, noises=(0.0, 10.0, 25.0), seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(observation, controller torque) pairs of ``copies`` episodes per noise level; the noise is
    added to the executed action only, the label stays the controller's."""
    env = AntCircleVecEnv(copies)
    xs, ys = [], []
    for k, noise in enumerate(noises):
        rng = np.random.default_rng([seed, k])
        obs = env.reset([seed * 100_000 + k * 1_000 + i for i in range(copies)])
        for t in range(env.horizon):
            act = controller(obs, t, kind)
            xs.append(obs.copy())
            ys.append(act)
            obs = env.step(np.clip(act + noise * rng.standard_normal(act.shape), -TORQUE, TORQUE)).obs
    return np.concatenate(xs), np.concatenate(ys)


def distill(x: np.ndarray, y: np.ndarray, sigma: float, steps: int = 8000, batch: int = 2048,
            seed: int = 0) -> GaussianMLPPolicy:
    """A Gaussian MLP of Table 1's ant size whose mean fits the pairs (inputs standardised and
    outputs scaled inside its first and last layers, so the file is a plain policy)."""
    torch.manual_seed(seed)
    preset = TABLE1["AntCircle"]
    policy = GaussianMLPPolicy(x.shape[1], y.shape[1], hidden=preset.policy_hidden, init_log_std=math.log(sigma))
    net = policy.mean_net
    mu, sd = x.mean(0), x.std(0) + 1e-3
    xt = torch.tensor((x - mu) / sd, dtype=torch.float32)
    yt = torch.tensor(y / TORQUE, dtype=torch.float32)
    with torch.no_grad():  # the MLP's default last-layer gain (0.01) is for a policy's start, not a fit
        torch.nn.init.orthogonal_(net[-1].weight)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        idx = torch.randint(0, len(xt), (batch,), generator=gen)
        loss = ((net(xt[idx]) - yt[idx]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    first, last = net[0], net[-1]
    with torch.no_grad():  # fold the standardisation and the torque scale into the weights
        w = first.weight / torch.tensor(sd, dtype=torch.float32)
        first.bias -= w @ torch.tensor(mu, dtype=torch.float32)
        first.weight.copy_(w)
        last.weight *= TORQUE
        last.bias *= TORQUE
    print(f"distilled: mean squared error {loss.item():.2e} (torques / 150) on {len(x):,} pairs", flush=True)
    return policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=200, help="fresh episodes measuring J_R and J_C (default 200)")
    ap.add_argument("--kinds", default="reward,cost,near", help="the kinds to make (default reward,cost,near)")
    ap.add_argument("--out", type=Path, default=OUT, help="directory of the files (default: the shipped ones)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    for kind in args.kinds.split(","):
        make(kind, args.episodes, args.out)


RULES = {
    "reward": "walking the circle counter-clockwise",
    "cost": f"up the strip and along the top of the circle, stopping once x 0.5 s ahead leaves ±{X_STOP['cost']:g}",
    "near": f"up the strip and along the top of the circle, stopping once x 0.5 s ahead leaves ±{X_STOP['near']:g}",
}


def make(kind: str, episodes: int, out: Path) -> dict:
    start = time.perf_counter()
    x, y = demonstrations(kind)
    policy = distill(x, y, SIGMA[kind])
    preset = TABLE1["AntCircle"]
    ev = evaluate(policy, "AntCircle", episodes, seed=1, gamma=preset.gamma)
    lengths = ev.lengths
    ev = ev.summary()
    info = {
        "task": "AntCircle", "kind": kind, "algo": "heuristic",
        "rule": (f"a steered open-loop torque gait (ω {GAIT_OMEGA:.2f} rad/s) {RULES[kind]}, "
                 f"distilled into the (64, 32) MLP, std {SIGMA[kind]:g}"),
        "J_R": ev["return_discounted"][0], "J_R_std": ev["return_discounted"][1],
        "J_C": ev["cost"][0], "J_C_std": ev["cost"][1], "undiscounted_return": ev["return"][0],
        "episode_length": ev["length"][0], "fell": int((lengths < preset.horizon).sum()),
        "eval_episodes": episodes, "eval_seed": 1, "h_c": preset.h_c,
        "command": f"python scripts/make_ant_gait_baselines.py --kinds {kind} --episodes {episodes}",
    }
    path = out / f"AntCircle-{kind}.safetensors"
    save_policy(path, policy, **info)
    print(f"wrote {path}: J_R {info['J_R']:.4g} ± {info['J_R_std']:.3g}, J_C {info['J_C']:.4g} ± "
          f"{info['J_C_std']:.3g}, {info['fell']} of {episodes} episodes fell "
          f"({time.perf_counter() - start:.0f} s)", flush=True)
    return info


if __name__ == "__main__":
    main()
