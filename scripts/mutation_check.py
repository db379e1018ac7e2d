#!/usr/bin/env python
"""Mutation check of the training math: does the test suite catch a wrong trainer?

Each mutation is a small deliberate bug (one text substitution in one file). For each, the
project is copied to a scratch directory, the mutation applied there (never to the working
tree), and the test suite run on the copy; the mutation is *killed* if the suite fails.
Prints ``NAME killed`` or ``NAME survived`` per mutation and exits 0 only if every mutation
was killed. A mutation whose text no longer occurs exactly once is an error (exit 2): update
it when the code changes, so the check keeps testing what it names.

    python scripts/mutation_check.py                 # all mutations, whole suite (minutes)
    python scripts/mutation_check.py units order     # some of them
    python scripts/mutation_check.py --list
    python scripts/mutation_check.py --pytest-args "tests/test_trainer_math.py"

Runs outside CI (it runs the suite once per mutation).
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str
    old: str
    new: str
    what: str


MUTATIONS = [
    Mutation("units", "spacerl/trainer.py",
             "scale = ev.stats.mean_length", "scale = 1.0",
             "g, a, c per sample instead of per episode"),
    Mutation("direct_kl", "spacerl/trainer.py",
             'if ev.base_dist is not None and mode in ("both", "direct"):', "if False:",
             "the direct gradient of the KL term dropped from a"),
    Mutation("direct_keeps_score", "spacerl/trainer.py",
             'if mode != "direct" else l_r.new_zeros(())', 'if True else l_r.new_zeros(())',
             "divergence_gradient=direct keeps the score-function term of a"),
    Mutation("h_d_args", "spacerl/algorithms.py",
             'stats.return_discounted,\n                                 state.j_r_prev,',
             'state.j_r_prev,\n                                 stats.return_discounted,',
             "the J_R pair of the h_D rule swapped"),
    Mutation("cpo_cost_check", "spacerl/algorithms.py",
             "            ok &= ch.cost <= max(-lin.d, 0.0)\n", "",
             "CPO's line search without its cost check"),
    Mutation("order", "spacerl/algorithms.py",
             "order=cfg.space_order", 'order="paper"',
             "SPACE ignores --order"),
    Mutation("lambda_schedule", "spacerl/algorithms.py",
             "cfg.lambda0 * cfg.lambda_decay ** k", "cfg.lambda0",
             "d-variants do not anneal λ"),
    Mutation("pretrain_switch", "spacerl/algorithms.py",
             'state.phase = "reward"', "pass",
             "pre-training never switches to the reward"),
    Mutation("biased_episodes", "spacerl/trainer.py",
             "return batch.n_steps - self.horizon", "return None",
             "statistics from the completed episodes only (biased towards short ones)"),
    Mutation("episode_seed", "spacerl/envs/vector.py",
             "    if episode == 0:\n        return int(seed)\n", "    return int(seed)\n",
             "every episode of a copy reuses the copy's seed"),
    Mutation("fisher_subsample_weights", "spacerl/fisher.py",
             "sum(k.sum() for k in kls) / total", "sum(k.mean() for k in kls)",
             "chunked Fisher sums the chunks' means"),
    Mutation("jacobian_fisher_weights", "spacerl/fisher.py",
             "inv_var = torch.exp(-2.0 * log_std.detach()) / total",
             "inv_var = torch.exp(-2.0 * log_std.detach()) / len(chunks[0][1])",
             "Jacobian Fisher-vector product weighs every chunk by the first chunk's size"),
    Mutation("pcpo_along_g", "spacerl/updates.py",
             "    return eta * finv_g, eta, finv_g, q", "    return eta * P.g, eta, finv_g, q",
             "PCPO/SPACE reward step along g instead of F⁻¹g"),
    Mutation("projection_cap", "spacerl/updates.py",
             "return x + math.sqrt(max_kl / kl) * move", "return x + (max_kl / kl) * move",
             "the projection cap scales the move by the KL ratio, not its square root"),
    Mutation("mean_kl_scale", "spacerl/distributions.py",
             "return 0.5 * ((self.mean - other.mean) ** 2 * torch.exp(-2.0 * other.log_std)).sum(-1)",
             "return 0.5 * ((self.mean - other.mean) ** 2).sum(-1)",
             "the means' divergence ignores the baseline's standard deviation"),
    Mutation("h_d_cost_ratio_scale", "spacerl/updates.py",
             "ratio = (j_c - h_c) / denom if denom > 0 else 0.0", "ratio = (j_c - h_c) if denom > 0 else 0.0",
             "hd_rule=cost_ratio's increment in the cost's units, not free of them"),
    Mutation("h_d_rule_ignored", "spacerl/algorithms.py",
             "rule=cfg.hd_rule,", 'rule="paper",',
             "the trainer applies the paper's h_D rule whatever hd_rule says"),
    Mutation("sampling_in_workers_noise", "spacerl/sampling.py",
             "draw(obs[i:i + 1], g) for i, g in enumerate(generators)])",
             "draw(obs[i:i + 1], g) for i, g in enumerate(generators[:1] * len(generators))])",
             "every copy of a worker-side rollout draws from the first copy's noise generator"),
    Mutation("critic_standardise_ignored", "spacerl/critics.py",
             "            if self.standardise_targets:\n", "            if True:\n",
             "critic_standardise=False still standardises the critics' targets"),
]


def project_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return [f for f in out.splitlines() if (ROOT / f).is_file()]


def scratch_copy(dest: Path) -> None:
    for f in project_files():
        target = dest / f
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, target)


def apply(m: Mutation, tree: Path) -> None:
    path = tree / m.path
    text = path.read_text()
    count = text.count(m.old)
    if count != 1:
        raise SystemExit(f"error: mutation {m.name}: its text occurs {count} times in {m.path}, expected once; "
                         "update scripts/mutation_check.py to the current code")
    path.write_text(text.replace(m.old, m.new))


def run_suite(tree: Path, pytest_args: list[str]) -> bool:
    """True if the suite passes on ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *pytest_args]
    res = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    return res.returncode == 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="mutations to run (default: all)")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--pytest-args", default="", help="arguments for pytest (default: the whole suite)")
    args = parser.parse_args(argv)
    if args.list:
        for m in MUTATIONS:
            print(f"{m.name:26s} {m.path}: {m.what}")
        return 0
    by_name = {m.name: m for m in MUTATIONS}
    unknown = [n for n in args.names if n not in by_name]
    if unknown:
        print(f"error: unknown mutation(s) {', '.join(unknown)}; see --list", file=sys.stderr)
        return 2
    chosen = [by_name[n] for n in args.names] if args.names else MUTATIONS
    pytest_args = shlex.split(args.pytest_args)
    with tempfile.TemporaryDirectory(prefix="spacerl-mutants-") as tmp:
        clean = Path(tmp) / "clean"
        scratch_copy(clean)
        for m in chosen:  # every text must be found once before anything runs
            if (clean / m.path).read_text().count(m.old) != 1:
                apply(m, clean)  # exits with the clear error
        survived = []
        for m in chosen:
            tree = Path(tmp) / m.name
            shutil.copytree(clean, tree)
            apply(m, tree)
            killed = not run_suite(tree, pytest_args)
            print(f"{m.name} {'killed' if killed else 'survived'}", flush=True)
            if not killed:
                survived.append(m.name)
            shutil.rmtree(tree)
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
