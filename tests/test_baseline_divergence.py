"""J_D of the shipped baselines against each task's initial policy (issue 26): measured the way
the trainer measures its ``divergence`` column, recorded in the files, shown by
``spacerl baseline info`` / ``list``."""

import pytest

from spacerl.baseline_training import DIVERGENCE_KEYS, measure_divergence, record_divergence
from spacerl.baselines import builtin_path
from spacerl.checkpoint import load_policy
from tests.cli_helpers import one_error, run

#: shipped files that must record J_D (the traffic controllers are being remade, issue 23; theirs
#: come with them)
RECORDED = [(t, k) for t in ("PointCircle", "PointGather", "AntCircle", "AntGather") for k in ("cost", "reward", "near")]
RECORDED += [("CarRacing", k) for k in ("demo", "demo-v1", "cost", "near", "reward")]
RECORDED += [(t, k) for t in ("AntCircle", "AntGather") for k in ("cost-v1", "reward-v1", "near-v1")]


def test_measured_j_d_matches_the_value_recorded_in_the_shipped_file():
    """A fresh measurement on point circle reproduces the recorded J_D (same episodes and seed)."""
    info = load_policy(builtin_path("PointCircle", "cost"))[1]
    m = measure_divergence("builtin:cost", "PointCircle", episodes=info["J_D_episodes"], seed=info["J_D_seed"])
    assert m["J_D_episodes"] == info["J_D_episodes"]
    assert m["J_D"] == pytest.approx(info["J_D"], rel=1e-4)
    assert m["J_D_std"] == pytest.approx(info["J_D_std"], rel=1e-3)
    # another kind's J_D is far outside that tolerance, so the comparison can tell the files apart
    other = load_policy(builtin_path("PointCircle", "reward"))[1]
    assert abs(other["J_D"] - info["J_D"]) > 100 * 1e-4 * info["J_D"]


def test_j_d_is_the_divergence_column_of_the_first_update(tmp_path):
    """The measurement is update 0's ``divergence`` of a run with Table 1's settings, seed 0."""
    from spacerl.api import train

    m = measure_divergence("builtin:near", "PointGather", episodes=20, seed=3)
    result = train("PointGather", algo="space", baseline="builtin:near", run_dir=tmp_path / "r", updates=1,
                   batch_size=20 * 15, seed=3, progress=False, tensorboard=False)
    assert result.rows[0]["divergence"] == pytest.approx(m["J_D"], rel=1e-6)
    assert m["J_D_episodes"] == result.rows[0]["episodes"] == 20
    assert m["J_D_per_step"] == pytest.approx(m["J_D"] / 15, rel=1e-6)  # point gather never ends early


def _initial_policy(task, seed):
    """π⁰ of a run with ``seed``: the trainer seeds torch with the run seed, then builds the policy."""
    import torch

    from spacerl.config import TABLE1
    from spacerl.policies import policy_for_spaces
    from spacerl.tasks import make_env

    env = make_env(task)
    torch.manual_seed(seed)
    p = TABLE1[task]
    pi0 = policy_for_spaces(env.observation_space, env.action_space, p.policy_hidden, "tanh", p.init_log_std)
    env.close()
    return pi0


def test_a_baseline_equal_to_the_initial_policy_has_zero_j_d():
    """KL(π⁰ ‖ π⁰) = 0: the seed-0 initial policy as the baseline gives J_D = 0 (so the measurement
    uses π⁰ of seed 0), and the seed-1 initial policy does not."""
    from spacerl.baselines import PolicyBaseline

    same = measure_divergence(PolicyBaseline(_initial_policy("PointGather", 0), "pi0"), "PointGather", episodes=5)
    other = measure_divergence(PolicyBaseline(_initial_policy("PointGather", 1), "pi0 of seed 1"), "PointGather",
                               episodes=5)
    assert same["J_D"] == pytest.approx(0, abs=1e-9) and same["J_D_episodes"] == 5
    assert other["J_D"] > 1e-3


def test_record_divergence_writes_the_info_and_keeps_the_weights(tmp_path):
    import shutil

    import torch

    f = tmp_path / "b.safetensors"
    shutil.copy(builtin_path("PointGather", "cost"), f)
    before, info0 = load_policy(f)
    info0 = {k: v for k, v in info0.items() if k not in DIVERGENCE_KEYS}
    info = record_divergence(f, episodes=4, seed=1)
    after, stored = load_policy(f)
    assert stored == info and {k: stored[k] for k in info0} == info0
    assert stored["J_D_episodes"] == 4 and stored["J_D_seed"] == 1 and "--episodes 4 --seed 1" in stored["J_D_measured_by"]
    for (k, a), b in zip(before.state_dict().items(), after.state_dict().values()):
        assert torch.equal(a, b), k


@pytest.mark.parametrize("task,kind", RECORDED)
def test_shipped_baselines_record_j_d(task, kind):
    info = load_policy(builtin_path(task, kind))[1]
    assert all(k in info for k in DIVERGENCE_KEYS), sorted(info)
    assert info["J_D"] > 0 and info["J_D_episodes"] >= 3 and info["J_D_seed"] == 0


def test_baseline_info_and_list_show_j_d(capsys, tmp_path):
    rc, out, err = run(capsys, "baseline", "info", "builtin:demo", "--task", "CarRacing")
    assert rc == 0, err
    info = load_policy(builtin_path("CarRacing", "demo"))[1]
    shown = next(ln for ln in out.splitlines() if ln.strip().startswith("J_D:"))
    assert float(shown.split(":", 1)[1]) == pytest.approx(info["J_D"], rel=1e-3), shown  # info rounds to 4 digits
    rc, out, err = run(capsys, "baseline", "list")
    assert rc == 0, err
    for task, kind in RECORDED:
        line = next(ln for ln in out.splitlines() if task in ln and f"builtin:{kind} " in ln)
        assert f"J_D {load_policy(builtin_path(task, kind))[1]['J_D']:.4g}" in line, line
    # a file without J_D says so, and how to measure it
    f = tmp_path / "old.safetensors"
    policy, old = load_policy(builtin_path("PointGather", "cost"))
    from spacerl.checkpoint import save_policy

    save_policy(f, policy, **{k: v for k, v in old.items() if k not in DIVERGENCE_KEYS})
    rc, out, err = run(capsys, "baseline", "info", f)
    assert rc == 0 and "J_D: not recorded" in out and "spacerl baseline divergence" in out


def test_baseline_divergence_command(capsys, tmp_path):
    rc, out, err = run(capsys, "baseline", "divergence", "builtin:cost", "--task", "PointGather", "--episodes", "3")
    assert rc == 0, err
    m = measure_divergence("builtin:cost", "PointGather", episodes=3)
    assert f"J_D {m['J_D']:.4g}" in out and "over 3 episodes" in out
    for bad in (["builtin:cost"], ["builtin:nope", "--task", "PointGather"], [tmp_path / "missing.safetensors"],
                ["builtin:cost", "--task", "NoSuchTask"]):
        one_error(*run(capsys, "baseline", "divergence", *bad)[::2])
    rc, _, err = run(capsys, "baseline", "divergence", "builtin:cost", "--task", "PointGather", "--episodes", "0")
    assert rc == 2 and "Traceback" not in err
