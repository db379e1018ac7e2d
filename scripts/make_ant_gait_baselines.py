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

Usage: ``python scripts/make_ant_gait_baselines.py [--tasks AntCircle,AntGather] [--kinds reward,cost,near]
[--episodes 200] [--out DIR]``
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
from spacerl.envs.mujoco.ant import AntCircleVecEnv, AntGatherVecEnv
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
#: noise of 15; a stopped ant jiggled by it drifts out of the strip, so the stopping kinds have 5
SIGMA = {"reward": 15.0, "cost": 5.0, "near": 5.0}
# AntGather: seek the apple its sensors see best; cost and near also steer off bombs (each bomb
# reading counts AVOID times, spread to its neighbouring bins at 0.8) and stop while a bomb reads
# above STOP_AT within 40° of the direction of travel (intensity 1 − distance/6: 0.5 is 3 m away)
AVOID = {"reward": 0.0, "near": 2.0, "cost": 4.0}
STOP_AT = {"reward": None, "near": 0.5, "cost": 0.3}
SCAN = 0.8  # rad: with nothing in view, walk this far left of straight on (a wide left-turning search)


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


def quarter_turn(v: np.ndarray, part: str) -> np.ndarray:
    """The gait turned by −90° on the body: each leg takes the next leg's pattern. The ant is
    symmetric under a quarter turn; the actuators are in the model's order (hip_4, ankle_4, hip_1,
    …), so the next leg is the next pair; an ankle whose axis turns into the next one's negative
    (hip_4 → hip_1's leg and hip_2 → hip_3's: pairs 1 and 3 here) takes the negated torque:
    ``part`` is ``"T"`` (amplitudes), ``"phi"`` (phases: +π for a negated ankle), ``"dphi"`` (a
    change of phase) or ``"b"`` (biases: negated)."""
    out = np.empty_like(v)
    for pair in range(4):
        nxt = (pair + 1) % 4
        out[2 * pair] = v[2 * nxt]
        negate = pair % 2 == 1
        if part == "b":
            out[2 * pair + 1] = -v[2 * nxt + 1] if negate else v[2 * nxt + 1]
        elif part == "phi":
            out[2 * pair + 1] = v[2 * nxt + 1] + (np.pi if negate else 0.0)
        else:
            out[2 * pair + 1] = v[2 * nxt + 1]
    return out


# AntGather's gait: its sensors look ±90° around the torso's x axis, where the gait above, at 108°,
# does not walk; turned a quarter it walks at about 21° (16.6 ± 2.6 m in an episode, 64 of 64 without a fall)
TURNED_T, TURNED_PHI, TURNED_BIAS = quarter_turn(GAIT_T, "T"), quarter_turn(GAIT_PHI, "phi"), quarter_turn(GAIT_BIAS, "b")
TURNED_DIRECTION = math.radians(21.0)
TURNED_LINE_DELTA = np.concatenate([quarter_turn(LINE_DELTA[:8], "T"), quarter_turn(LINE_DELTA[8:16], "dphi"),
                                    quarter_turn(LINE_DELTA[16:], "b")])


def steered_gait(obs: np.ndarray, t: int, direction: np.ndarray, delta: np.ndarray, ku: float, kd: float,
                 turned: bool = False) -> np.ndarray:
    """The gait's torques at step ``t``, its constants bent by u·Δ towards ``direction`` (rad);
    ``turned``: the quarter-turned gait of AntGather."""
    amp0, phi0, bias0, gait_dir = ((TURNED_T, TURNED_PHI, TURNED_BIAS, TURNED_DIRECTION) if turned
                                   else (GAIT_T, GAIT_PHI, GAIT_BIAS, GAIT_DIRECTION))
    heading = yaw(obs[:, 3:7]) + gait_dir
    err = (direction - heading + np.pi) % (2.0 * np.pi) - np.pi
    u = np.clip(ku * err - kd * obs[:, 20], -1.0, 1.0)[:, None]  # qvel[5]: the torso's yaw rate
    amp = np.clip(amp0 + u * delta[:8], 0.0, TORQUE)
    phase = phi0 + u * delta[8:16]
    bias = bias0 + u * delta[16:]
    return np.clip(bias + amp * np.sin(GAIT_OMEGA * t * DT + phase), -TORQUE, TORQUE)


def gather_controller(obs: np.ndarray, t: int, kind: str) -> np.ndarray:
    """AntGather: walk towards the sensor bin with the best score (apple reading less AVOID times the
    bombs' near it), left in a wide search when none scores above 0; stop while a bomb is close
    ahead (cost, near)."""
    apples, bombs = obs[:, 32:42], obs[:, 42:52]
    n_bins = apples.shape[1]
    bins = np.radians(-90.0 + 180.0 / n_bins * (np.arange(n_bins) + 0.5))  # the bins' centres against the x axis
    danger = np.maximum.reduce([bombs, 0.8 * np.roll(bombs, 1, axis=1), 0.8 * np.roll(bombs, -1, axis=1)])
    score = apples - AVOID[kind] * danger
    best = np.argmax(score, axis=1)
    seen = score[np.arange(len(obs)), best] > 0.0
    psi = yaw(obs[:, 3:7])
    direction = np.where(seen, psi + bins[best], psi + TURNED_DIRECTION + SCAN)
    walk = steered_gait(obs, t, direction, TURNED_LINE_DELTA, LINE_KU, LINE_KD, turned=True)
    if STOP_AT[kind] is None:
        return walk
    ahead = np.abs(bins - TURNED_DIRECTION) < math.radians(40.0)
    return walk * ~(bombs[:, ahead] > STOP_AT[kind]).any(axis=1)[:, None]


def controller(obs: np.ndarray, t: int, kind: str = "reward", task: str = "AntCircle") -> np.ndarray:
    """The torques of ``kind``'s controller for a batch of observations of ``task`` at step ``t``.
    AntCircle: ``reward`` walks the circle; ``cost`` and ``near`` walk up the strip and along the
    top of the circle and stop (zero torque) once x predicted 0.5 s ahead (qvel[0] the torso's x
    velocity) leaves ±x_stop — the ant coasts up to half a metre after its last stride. AntGather:
    :func:`gather_controller`."""
    if task == "AntGather":
        return gather_controller(obs, t, kind)
    if kind == "reward":
        return steered_gait(obs, t, circle_field(obs[:, -3:-1]), STEER_DELTA, STEER_KU, STEER_KD)
    walk = steered_gait(obs, t, strip_field(obs[:, -3:-1]), LINE_DELTA, LINE_KU, LINE_KD)
    ahead = obs[:, -3] + STOP_LOOKAHEAD * obs[:, 15]
    return walk / (1.0 + np.exp((np.abs(ahead) - X_STOP[kind]) / 0.03))[:, None]


def demonstrations(task: str, kind: str, copies: int = 64, noises=(0.0, 10.0, 25.0),
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(observation, controller torque) pairs of ``copies`` episodes per noise level; the noise is
    added to the executed action only, the label stays the controller's."""
    env = (AntGatherVecEnv if task == "AntGather" else AntCircleVecEnv)(copies)
    xs, ys = [], []
    for k, noise in enumerate(noises):
        rng = np.random.default_rng([seed, k])
        obs = env.reset([seed * 100_000 + k * 1_000 + i for i in range(copies)])
        for t in range(env.horizon):
            act = controller(obs, t, kind, task)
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
    ap.add_argument("--tasks", default="AntCircle,AntGather", help="the tasks (default AntCircle,AntGather)")
    ap.add_argument("--kinds", default="reward,cost,near", help="the kinds to make (default reward,cost,near)")
    ap.add_argument("--episodes", type=int, default=200, help="fresh episodes measuring J_R and J_C (default 200)")
    ap.add_argument("--out", type=Path, default=OUT, help="directory of the files (default: the shipped ones)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    for task in args.tasks.split(","):
        for kind in args.kinds.split(","):
            make(task, kind, args.episodes, args.out)


RULES = {
    ("AntCircle", "reward"): "walking the circle counter-clockwise",
    ("AntCircle", "cost"): f"up the strip and along the top of the circle, stopping once x 0.5 s ahead leaves "
                           f"±{X_STOP['cost']:g}",
    ("AntCircle", "near"): f"up the strip and along the top of the circle, stopping once x 0.5 s ahead leaves "
                           f"±{X_STOP['near']:g}",
    ("AntGather", "reward"): "turned a quarter, towards the apple its sensors see best",
    ("AntGather", "cost"): f"turned a quarter, towards the best apple less {AVOID['cost']:g}× the bombs near it, "
                           f"stopping while a bomb reads above {STOP_AT['cost']} ahead",
    ("AntGather", "near"): f"turned a quarter, towards the best apple less {AVOID['near']:g}× the bombs near it, "
                           f"stopping while a bomb reads above {STOP_AT['near']} ahead",
}


def make(task: str, kind: str, episodes: int, out: Path) -> dict:
    start = time.perf_counter()
    x, y = demonstrations(task, kind)
    policy = distill(x, y, SIGMA[kind])
    preset = TABLE1[task]
    ev = evaluate(policy, task, episodes, seed=1, gamma=preset.gamma)
    lengths = ev.lengths
    ev = ev.summary()
    info = {
        "task": task, "kind": kind, "algo": "heuristic",
        "rule": (f"a steered open-loop torque gait (ω {GAIT_OMEGA:.2f} rad/s) {RULES[task, kind]}, "
                 f"distilled into the (64, 32) MLP, std {SIGMA[kind]:g}"),
        "J_R": ev["return_discounted"][0], "J_R_std": ev["return_discounted"][1],
        "J_C": ev["cost"][0], "J_C_std": ev["cost"][1], "undiscounted_return": ev["return"][0],
        # episodes that ended before the horizon: falls (a gather episode also ends once all 16
        # objects are caught, far more than an episode of 10 s walks to)
        "episode_length": ev["length"][0], "fell": int((lengths < preset.horizon).sum()),
        "eval_episodes": episodes, "eval_seed": 1, "h_c": preset.h_c,
        "command": f"python scripts/make_ant_gait_baselines.py --tasks {task} --kinds {kind} --episodes {episodes}",
    }
    path = out / f"{task}-{kind}.safetensors"
    save_policy(path, policy, **info)
    print(f"wrote {path}: J_R {info['J_R']:.4g} ± {info['J_R_std']:.3g}, J_C {info['J_C']:.4g} ± "
          f"{info['J_C_std']:.3g}, {info['fell']} of {episodes} episodes fell "
          f"({time.perf_counter() - start:.0f} s)", flush=True)
    return info


if __name__ == "__main__":
    main()
