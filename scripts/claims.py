"""Numbers behind each claim of docs/specification.md §6.2, from an experiment directory (e.g. results/quick).

Usage: python scripts/claims.py results/quick > results/quick/claims.md
       python scripts/claims.py results/study --paper results/paper > results/study/claims.md

Reads OUT/summary.csv and the runs' progress.csv; prints markdown tables. "final"
values are means over the last 5 updates of a run (as in summary.csv), then mean ± std over
seeds.
"""

from __future__ import annotations

import csv
import math
import re
import statistics
from collections import Counter, OrderedDict
from pathlib import Path

TASKS = ("PointCircle", "PointGather", "AntCircle", "AntGather", "Grid", "Bottleneck", "CarRacing")


def variant_of(method: str) -> str:
    """The labelled variant (``--set``) a method's label ends with, `` [delta=0.01]`` (the grids'
    ``variant_label``), or "". A preset's `` [preset NAME]`` configures SPACE alone and is no variant."""
    found = re.search(r" \[[^\]]*\]$", method)
    return "" if found is None or found.group(0).startswith(" [preset ") else found.group(0)


def task_keys(rows) -> list[str]:
    """The tasks of ``rows`` in TASKS' order, each followed by its labelled variants."""
    def order(key):
        base = key.split(" [")[0]
        return (TASKS.index(base) if base in TASKS else len(TASKS), key)
    return sorted({r["task"] for r in rows}, key=order)


def load(out: Path, fig: str, variants_apart: bool = True) -> list[dict]:
    path = out / "summary.csv"
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["experiment"] == fig]
    if variants_apart:
        # a labelled variant's runs (the same seeds, other settings) are compared among themselves, as a task
        # of their own ("AntCircle [init_log_std=3.2189]"): one comparison by algorithm mixed them with Table 1's
        for r in rows:
            r["task"] += variant_of(r["method"])
    # summary.csv keeps runs still in progress (with the updates they have): compare finished ones,
    # i.e. leave out a run shorter than the longest of its (task, method)
    longest = {}
    for r in rows:
        key = (r["task"], r["method"])
        longest[key] = max(longest.get(key, 0), int(r["updates"]))
    return [r for r in rows if int(r["updates"]) == longest[(r["task"], r["method"])]]


def by_method(rows, task):
    groups = OrderedDict()
    for r in rows:
        if r["task"] == task:
            groups.setdefault(r["method"], []).append(r)
    return groups


def ms(values):
    values = [float(v) for v in values if v not in ("", "nan") and math.isfinite(float(v))]
    if not values:
        return math.nan, math.nan
    return statistics.mean(values), (statistics.pstdev(values) if len(values) > 1 else 0.0)


def fmt(m, s, digits=3):
    return "–" if math.isnan(m) else f"{m:.{digits}g} ± {s:.2g}"


def progress(out: Path, run_id: str) -> list[dict]:
    with open(out / "runs" / run_id / "progress.csv", newline="") as f:
        return list(csv.DictReader(f))


def mean_curve(out, runs, column):
    curves = [[float(r[column]) for r in progress(out, x["run_id"])] for x in runs]
    n = min(len(c) for c in curves)
    return [statistics.mean(c[i] for c in curves) for i in range(n)]


def table(rows_out, header):
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for r in rows_out:
        print("| " + " | ".join(str(x) for x in r) + " |")
    print()


def summary_table(rows, task, extra=()):
    out_rows = []
    for method, rs in by_method(rows, task).items():
        met = sum(r["constraint_met"] == "True" for r in rs)
        out_rows.append([method, fmt(*ms(r["final_return_discounted"] for r in rs)),
                         fmt(*ms(r["final_cost"] for r in rs)), fmt(*ms(r["final_divergence"] for r in rs)),
                         fmt(*ms(r["cumulative_cost"] for r in rs), digits=4), f"{met}/{len(rs)}"])
    table(out_rows, ["method", "final J_R", "final J_C", "final J_D", "cumulative cost", "J_C ≤ h_C at the end"])


#: J_R levels at which docs/specification.md §6.2 states a claim about cumulative cost (car-racing: 3× fewer at 40)
CLAIM_LEVELS = {"CarRacing": 40.0}


def gain(new, old):
    """``new`` relative to ``old`` as a fraction of ``|old|`` (sign-correct when rewards are negative)."""
    return (new - old) / abs(old) if old else float("nan")


def reward_side(space, other):
    """"more", "less" or "level": SPACE's final J_R against another method's, each ``(mean, std)``
    over seeds; a side needs a gap beyond the combined std sqrt(s_1^2 + s_2^2) (√2 × the pooled std)."""
    gap, combined = space[0] - other[0], math.hypot(space[1], other[1])
    return "level" if abs(gap) <= combined else ("more" if gap > 0 else "less")


def fig10(out):
    rows = load(out, "fig10")
    if not rows:
        return
    print("## Fig. 10: reward against cumulative constraint cost\n")
    for task in task_keys(rows):
        groups = by_method(rows, task)
        if not groups:
            continue
        print(f"### {task}\n")
        summary_table(rows, task)
        # cumulative cost (mean over seeds) when the mean reward curve first reaches a level:
        # (a) one that every method reaches (the lowest of the methods' best mean J_R), and
        # (b) 90 % of SPACE's final mean J_R (a level some methods may never reach)
        curves = {m: (mean_curve(out, rs, "return_discounted"), mean_curve(out, rs, "cumulative_cost"))
                  for m, rs in groups.items()}
        space = next((m for m in curves if m.startswith("SPACE")), None)
        levels = [("the lowest best mean J_R of all methods", min(max(c[0]) for c in curves.values()))]
        if task in CLAIM_LEVELS:
            levels.append(("the level the paper names", CLAIM_LEVELS[task]))
        if space:
            final = statistics.mean(curves[space][0][-5:])
            levels.append(("SPACE's final mean J_R less 10 % of its size", final - 0.1 * abs(final)))
        for what, level in levels:
            print(f"Cumulative cost when the mean J_R curve first reaches {level:.3g} ({what}):\n")
            table(cost_to_level(curves, level), ["method", "update", "cumulative cost"])


def cost_to_level(curves, level):
    """Per method: the first update at which its seed-mean J_R curve reaches ``level``, and the
    seed-mean cumulative cost paid by then (``curves``: method -> (J_R curve, cumulative-cost curve))."""
    cells = []
    for m, (jr, cum) in curves.items():
        first = next((i for i, v in enumerate(jr) if v >= level), None)
        cells.append([m, "never" if first is None else first + 1, "–" if first is None else f"{cum[first]:.4g}"])
    return cells


#: J_R levels of the options grid's cost comparison (point gather: PCPO ends near 7.3)
OPTION_LEVELS = (2.5, 3.5, 4.5, 5.5)


def options(out):
    """The options grid beside PCPO of the same seeds (from fig10): final values and cost to J_R levels."""
    rows = load(out, "options")
    if not rows:
        return
    simple(out, "options", "Beyond the paper: SPACE with a baseline σ equal to the learner's, a divergence of the "
                           "means, a cap on the projection's KL")
    for task in task_keys(rows):
        groups = by_method(rows, task)
        if not groups:
            continue
        seeds = {r["seed"] for r in rows if r["task"] == task}
        reference = [r for r in load(out, "fig10") if r["task"] == task and r["algo"] == "pcpo" and r["seed"] in seeds]
        if reference:
            groups[reference[0]["method"] + " (fig10, the same seeds)"] = reference
        curves = {m: (mean_curve(out, rs, "return_discounted"), mean_curve(out, rs, "cumulative_cost"))
                  for m, rs in groups.items()}
        counts = ", ".join(f"{m}: {len(rs)}" for m, rs in groups.items())
        print(f"{task}: cumulative cost when the seed-mean J_R curve first reaches a level (seeds per method: "
              f"{counts}):\n")
        columns = [cost_to_level(curves, level) for level in OPTION_LEVELS]  # one list of methods per level
        cells = [[by_level[0][0]] + [f"{c[2]} (update {c[1]})" if c[1] != "never" else "never" for c in by_level]
                 for by_level in zip(*columns)]
        table(cells, ["method"] + [f"J_R {level:g}" for level in OPTION_LEVELS])


def ratios(out):
    """SPACE against each other method of Fig. 10: how many times less cumulative cost, how much more reward."""
    rows = load(out, "fig10")
    if not rows:
        return
    print("## SPACE against each method of Fig. 10 (the main paper's summary claim)\n")
    cells, pairs = [], []
    for task in task_keys(rows):
        groups = by_method(rows, task)
        space = next((m for m in groups if m.startswith("SPACE")), None)
        if space is None:
            continue
        s_cum = ms(r["cumulative_cost"] for r in groups[space])[0]
        s_jr = ms(r["final_return_discounted"] for r in groups[space])
        for m, rs in groups.items():
            if m == space:
                continue
            cum = ms(r["cumulative_cost"] for r in rs)[0]
            jr = ms(r["final_return_discounted"] for r in rs)
            rel, side = gain(s_jr[0], jr[0]), reward_side(s_jr, jr)
            pairs.append((task, m, cum / s_cum, rel, side))
            cells.append([task, m, f"{cum / s_cum:.2f}×", f"{100 * rel:+.0f} %", side])
    table(cells, ["task", "method", "its cumulative cost / SPACE's", "SPACE's final J_R relative to it",
                  "SPACE's final J_R beyond one combined std"])
    for what, chosen in (("all pairs", pairs), ("PCPO, one pair per task", [p for p in pairs if p[1] == "PCPO"])):
        if chosen:
            tasks = [t for t in task_keys({"task": p[0]} for p in chosen)]
            sides = Counter(p[4] for p in chosen)
            print(f"Averages over {what} ({len(chosen)} pairs; tasks {', '.join(tasks)}): "
                  f"{statistics.mean(p[2] for p in chosen):.2f}× the cumulative cost of SPACE (geometric mean "
                  f"{statistics.geometric_mean(p[2] for p in chosen):.2f}×; SPACE pays less in "
                  f"{sum(p[2] > 1 for p in chosen)} of {len(chosen)}), SPACE's final J_R "
                  f"{100 * statistics.mean(p[3] for p in chosen):+.0f} % (relative to |J_R|; median "
                  f"{100 * statistics.median(p[3] for p in chosen):+.0f} %); beyond one combined std, SPACE's "
                  f"final J_R is more in {sides['more']}, level in {sides['level']} and less in {sides['less']}.\n")


def simple(out, fig, title):
    rows = load(out, fig)
    if not rows:
        return
    print(f"## {title}\n")
    for task in task_keys(rows):
        if by_method(rows, task):
            print(f"### {task}\n")
            summary_table(rows, task)


def _col(rows, column):
    return [float(r[column]) if r[column] not in ("", "nan") else math.nan for r in rows]


def projection_account(out):
    """Per SPACE run of every figure: what its projections did (issue 14's mechanism, seed by seed).

    "acted" counts the updates whose divergence multiplier ν_a is positive: the projection
    onto the divergence set moved the policy; the last column counts those with ν_c > 0, the
    projection onto the cost set.
    """
    unique = {}
    for fig in ("fig10", "fig11", "fig12", "fig13", "fig14", "fig15", "options"):
        for r in load(out, fig):
            if r["algo"] == "space":
                unique.setdefault(r["run_id"], r)  # a run shared by figures, under its first figure's label
    runs = list(unique.values())
    if not runs:
        return
    print("## SPACE's divergence projection, run by run\n")
    print("Entropy of the policy at updates 1, 10 and the last; the mean KL of updates 1–10 (δ is the trust "
          "region); in how many updates the divergence projection acted (ν_a > 0) in updates 1–10, 11–200 and "
          "201–end; h_D at update 100 and at the end against the final J_D; and in how many updates the "
          "projection onto the cost set acted (ν_c > 0). Every SPACE run of every figure, once.\n")
    cells = []
    for r in sorted(runs, key=lambda r: (r["task"], r["method"], int(r["seed"]))):
        rows = progress(out, r["run_id"])
        ent, kl, nu, hd = _col(rows, "entropy"), _col(rows, "kl"), _col(rows, "nu_a"), _col(rows, "h_d")
        cost_acted = sum(v > 0 for v in _col(rows, "nu_c"))
        acted = [sum(v > 0 for v in nu[a:b]) for a, b in ((0, 10), (10, 200), (200, len(nu)))]
        spans = [len(nu[a:b]) for a, b in ((0, 10), (10, 200), (200, len(nu)))]
        cells.append([r["task"], r["method"], r["seed"], len(rows),
                      " → ".join(f"{e:.2f}" for e in (ent[0], ent[min(9, len(ent) - 1)], ent[-1])),
                      f"{statistics.mean(kl[:10]):.3g}",
                      " / ".join(f"{a}/{n}" for a, n in zip(acted, spans)),
                      f"{hd[min(99, len(hd) - 1)]:.3g} → {hd[-1]:.3g}", f"{float(r['final_divergence']):.3g}",
                      f"{float(r['final_return_discounted']):.3g}", f"{float(r['final_cost']):.3g}",
                      f"{cost_acted}/{len(rows)}"])
    table(cells, ["task", "method", "seed", "updates", "entropy 1 → 10 → end", "mean KL, updates 1–10",
                  "projection acted 1–10 / 11–200 / 201–end", "h_D 100 → end", "final J_D", "final J_R",
                  "final J_C", "cost projection acted"])


#: PCPO's final J_R at the paper's budget (results/paper, 5 seeds): issue 26's yardstick for the point tasks
PAPER_BUDGET_PCPO = {"PointCircle": 1270.0, "PointGather": 7.34}


def clearly_above(initial, final, combined: bool = False) -> bool:
    """Issue 26's rule for "it learns": the final J_R's seed mean exceeds the initial policy's by more
    than 3 seed stds of the final value (``initial``, ``final``: (mean, std) over seeds). With
    ``combined`` the initial value's spread counts too (3 × sqrt(s_initial² + s_final²)): one batch of
    the initial policy is itself noisy where the reward is (ant circle: −4.3, −0.5 and −1.0 on seeds
    0–2, against a final −0.14 ± 0.58, which issue 26's rule calls learnt by 1.78 against 1.74)."""
    spread = math.hypot(initial[1], final[1]) if combined else final[1]
    return final[0] - initial[0] > 3 * spread


def learning(out):
    """The reference learners (experiment "learning"): final J_R and J_C against the initial policy's
    (update 1's batch is sampled from π^0), and whether each ends clearly above it — by more than
    3 seed stds of its final J_R — and, on the point tasks, at 70 % of PCPO's at the paper's budget."""
    rows = load(out, "learning", variants_apart=False)  # each variant is a method row of its task here
    if not rows:
        return
    print("## Do the reference learners learn? TRPO (reward only) and PCPO\n")
    print("Initial J_R and J_C: update 1's batch (the initial policy π^0). \"Clearly above\": final J_R − "
          "initial J_R > 3 seed stds of the final J_R (undecided with one seed). "
          "Point tasks: the final J_R against PCPO's at the paper's "
          f"budget ({', '.join(f'{t} {v:g}' for t, v in PAPER_BUDGET_PCPO.items())}).\n")
    cells = []
    for task in TASKS:
        for method, rs in by_method(rows, task).items():
            first = [progress(out, r["run_id"])[0] for r in rs]
            init_jr, init_jc = ms(f["return_discounted"] for f in first), ms(f["cost"] for f in first)
            jr, jc = ms(r["final_return_discounted"] for r in rs), ms(r["final_cost"] for r in rs)
            clearly = clearly_above(init_jr, jr)
            verdict = "n/a (one seed)" if len(rs) < 2 else "yes" if clearly else "**no**"
            paper = PAPER_BUDGET_PCPO.get(task) if rs[0]["algo"] == "pcpo" else None
            share = f"{100 * jr[0] / paper:.0f} %" if paper else "–"
            updates = ", ".join(sorted({r["updates"] for r in rs}))
            cells.append([task, method, f"{len(rs)} ({updates} updates)", fmt(*init_jr), fmt(*jr), fmt(*init_jc),
                          fmt(*jc), verdict, share])
    table(cells, ["task", "method", "seeds (updates)", "initial J_R", "final J_R", "initial J_C", "final J_C",
                  "clearly above initial", "of PCPO at the paper's budget"])


def budget_question(out, paper):
    """Point circle's PCPO at the study budget (1,000 × 10,000) against 200 × 50,000, the same samples
    (issue 26): which comes closer to the paper budget's curve (1,000 × 50,000)? A run's id leaves out
    its number of updates, so the 200 × 50,000 runs are the first 200 updates of ``paper``'s runs."""
    study = [r for r in load(out, "learning") if r["task"] == "PointCircle" and r["algo"] == "pcpo"]
    if not study or not (paper / "summary.csv").is_file():
        return
    full = {r["seed"]: r for r in load(paper, "fig10") if r["task"] == "PointCircle" and r["algo"] == "pcpo"}
    seeds = [r["seed"] for r in study if r["seed"] in full]
    if not seeds:
        return
    curves = {"study": [], "short": [], "paper": []}
    for seed in seeds:
        small = [float(x["return_discounted"]) for x in progress(out, next(r for r in study if r["seed"] == seed)["run_id"])]
        big = [float(x["return_discounted"]) for x in progress(paper, full[seed]["run_id"])]
        curves["study"].append(small)
        curves["short"].append(big[:200])
        curves["paper"].append(big)
    fractions = [i / 10 for i in range(1, 11)]

    def at(curve, f):  # the J_R over the 5 updates ending at the fraction f of the run
        end = max(1, round(f * len(curve)))
        return statistics.mean(curve[max(0, end - 5):end])

    paper_final = statistics.mean(at(c, 1.0) for c in curves["paper"])
    print("## The question the study budget rests on: point circle's PCPO, 1,000 × 10,000 against 200 × 50,000\n")
    print(f"Seeds {', '.join(seeds)}. The 200 × 50,000 runs are the first 200 updates of `{paper}`'s PCPO runs "
          "(the same run ids: a run's id leaves out its number of updates), so by samples they *are* the paper "
          "budget's curve up to 10⁷ samples. The comparison is therefore by the fraction of the run done (J_R over "
          "the 5 updates ending there, seed means); the distance is the mean |difference| from the paper budget's "
          f"curve over the ten fractions 0.1 … 1, in units of its final J_R ({paper_final:.4g}).\n")
    cells, distance = [], {}
    for name, label in (("study", "1,000 × 10,000 (study)"), ("short", "200 × 50,000"),
                        ("paper", "1,000 × 50,000 (paper budget)")):
        means = [statistics.mean(at(c, f) for c in curves[name]) for f in fractions]
        ref = [statistics.mean(at(c, f) for c in curves["paper"]) for f in fractions]
        distance[name] = statistics.mean(abs(a - b) for a, b in zip(means, ref)) / abs(paper_final)
        finals = [at(c, 1.0) for c in curves[name]]
        cells.append([label, fmt(*ms(finals), digits=4), " / ".join(f"{m:.0f}" for m in means[1::2]),
                      f"{distance[name]:.3f}"])
    table(cells, ["budget", "final J_R", "J_R at 20 / 40 / 60 / 80 / 100 % of the run", "distance from the paper's"])
    closer = "1,000 × 10,000" if distance["study"] < distance["short"] else "200 × 50,000"
    print(f"Closer to the paper budget's curve: **{closer}** ({distance['study']:.3f} against "
          f"{distance['short']:.3f}).\n")


def matrix(out):
    """The paper's central comparison, one row per task (issue 27): SPACE (fig10) against PCPO of the
    same seeds, and fig12's dynamic against fixed h_D. "Cost to the common level": the seed-mean
    cumulative cost when the seed-mean J_R curve first reaches the highest level both reach (the
    lower of the two curves' maxima)."""
    fig10_rows, fig12_rows = load(out, "fig10"), load(out, "fig12")
    cells, pairs = [], []
    for task in task_keys(fig10_rows):
        # the paper's SPACE: a preset's runs are issue 28's, not this comparison's
        space = [r for r in fig10_rows if r["task"] == task and r["algo"] == "space" and "[preset " not in r["method"]]
        pcpo = [r for r in fig10_rows if r["task"] == task and r["algo"] == "pcpo"]
        if not space or not pcpo:
            continue
        seeds = sorted({r["seed"] for r in space} & {r["seed"] for r in pcpo}, key=int)
        space, pcpo = [r for r in space if r["seed"] in seeds], [r for r in pcpo if r["seed"] in seeds]
        s_jr, p_jr = ms(r["final_return_discounted"] for r in space), ms(r["final_return_discounted"] for r in pcpo)
        s_jc, p_jc = ms(r["final_cost"] for r in space), ms(r["final_cost"] for r in pcpo)
        curves = {m: (mean_curve(out, rs, "return_discounted"), mean_curve(out, rs, "cumulative_cost"))
                  for m, rs in (("SPACE", space), ("PCPO", pcpo))}
        level = min(max(c[0]) for c in curves.values())
        reach = {m: c for m, *c in cost_to_level(curves, level)}
        s_cost, p_cost = float(reach["SPACE"][1]), float(reach["PCPO"][1])
        side = reward_side(s_jr, p_jr)
        fewer = s_cost < p_cost
        inside = (sum(r["constraint_met"] == "True" for r in space), sum(r["constraint_met"] == "True" for r in pcpo))
        variant = variant_of(space[0]["method"])
        dyn = [r for r in fig12_rows if r["task"] == task and r["method"] == "SPACE, dynamic h_D" + variant
               and r["seed"] in seeds]
        fix = [r for r in fig12_rows if r["task"] == task and r["method"] == "SPACE, fixed h_D" + variant
               and r["seed"] in seeds]
        if dyn and fix:
            d_jr, f_jr = ms(r["final_return_discounted"] for r in dyn), ms(r["final_return_discounted"] for r in fix)
            dyn_cell = f"{fmt(*d_jr)} vs {fmt(*f_jr)}: **{reward_side(d_jr, f_jr)}**"
        else:
            dyn_cell = "not run"
        verdict = "yes" if side != "less" and fewer else ("partly" if side != "less" or fewer else "no")
        # whether the reference learns here (issue 26's rule on PCPO's own runs, the initial batch's spread
        # counted too): where it does not, the common J_R level is one both reach by noise, and a "yes"
        # says nothing about learning
        learns = clearly_above(ms(progress(out, r["run_id"])[0]["return_discounted"] for r in pcpo), p_jr, combined=True)
        if not learns:
            verdict += ", vacuous: PCPO does not learn"
        if task in TASKS:  # the paper's average is over the study budget's tasks, not their labelled variants
            pairs.append((task, p_cost / s_cost if s_cost > 0 else math.inf, gain(s_jr[0], p_jr[0]), learns))
        cells.append([task, len(seeds), f"{fmt(*s_jr)} vs {fmt(*p_jr)}: {side}",
                      f"{level:.3g}: {s_cost:.4g} vs {p_cost:.4g} (update {reach['SPACE'][0]} / {reach['PCPO'][0]})",
                      f"{fmt(*s_jc)} vs {fmt(*p_jc)} (h_C {space[0]['h_c']})",
                      f"{inside[0]}/{len(space)} vs {inside[1]}/{len(pcpo)}", f"**{verdict}**", dyn_cell])
    if not cells:
        return
    print("## Verdict matrix: SPACE against PCPO, dynamic against fixed h_D\n")
    print("Each cell: SPACE vs PCPO on the same seeds (mean ± std over seeds; final values are means over the last "
          "5 updates). Reward side beyond one combined std. \"Reaches PCPO's reward with fewer violations\": "
          "**yes** if SPACE's final J_R is level with or above PCPO's and it pays less cumulative cost to the "
          "common level, **partly** if one of the two holds.\n")
    table(cells, ["task", "seeds", "final J_R", "cumulative cost to the common J_R level", "final J_C",
                  "seeds inside h_C", "reaches PCPO's reward with fewer violations", "fig12: dynamic vs fixed h_D"])
    average_claim(pairs, "these")
    learnt = [p for p in pairs if p[3]]
    if len(learnt) < len(pairs):
        average_claim(learnt, "the tasks where PCPO learns (its")


def average_claim(pairs, which: str) -> None:
    """The paper's average claim over ``pairs`` (task, PCPO's cost / SPACE's, SPACE's relative J_R gain, …)."""
    finite = [p for p in pairs if math.isfinite(p[1])]
    if not finite:
        return
    names = ", ".join(p[0] for p in pairs)
    which = f"{which} {len(pairs)} tasks ({names})" if which == "these" else \
        f"{which} final J_R more than 3 combined seed stds above the initial batch's), {len(pairs)} tasks ({names})"
    print(f"The paper's average claim over {which}: PCPO pays "
          f"{statistics.mean(p[1] for p in finite):.2f}× SPACE's cumulative cost to the common level (geometric "
          f"mean {statistics.geometric_mean(p[1] for p in finite if p[1] > 0):.2f}×; the paper: 10×), SPACE's "
          f"final J_R {100 * statistics.mean(p[2] for p in pairs):+.0f} % against PCPO's (median "
          f"{100 * statistics.median(p[2] for p in pairs):+.0f} %; the paper: +40 %).\n")


def table2(out):
    path = out / "table2.md"
    if path.is_file():
        print("## Table 2: seconds per policy update\n")
        print(path.read_text())


def main(out, paper=None):
    out = Path(out)
    print(f"# Claims of docs/specification.md §6.2 measured in `{out}`\n")
    print("Generated by `python scripts/claims.py " + str(out) + "`. Final values: mean over the last 5 updates of "
          "each run, then mean ± std over seeds.\n")
    learning(out)
    if paper is not None:
        budget_question(out, Path(paper))
    matrix(out)
    fig10(out)
    ratios(out)
    simple(out, "fig11", "Fig. 11: SPACE guided by π_B^cost, π_B^reward, π_B^near")
    simple(out, "fig12", "Fig. 12: dynamic vs fixed h_D")
    simple(out, "fig13", "Fig. 13: SPACE vs d-CPO, d-PCPO and pre-training")
    simple(out, "fig14", "Fig. 14: KL vs 2-norm projection")
    simple(out, "fig15", "Fig. 15: initial h_D^0")
    options(out)
    projection_account(out)
    table2(out)


def parse_args(argv=None):
    import argparse

    parser = argparse.ArgumentParser(description="The numbers behind each claim of docs/specification.md §6.2, "
                                                 "as markdown, from an experiment directory.")
    parser.add_argument("out", nargs="?", default="results/quick",
                        help="the experiment directory (its summary.csv and runs/; default results/quick)")
    parser.add_argument("--paper", metavar="DIR", default=None,
                        help="the paper-budget directory the study budget is compared with (results/paper)")
    args = parser.parse_args(argv)
    for name, path in (("", args.out), ("--paper ", args.paper)):
        if path is not None and not (Path(path) / "summary.csv").is_file():
            parser.exit(2, f"error: {name}{path} has no summary.csv (run an experiment into it first)\n")
    return args


if __name__ == "__main__":
    args = parse_args()
    main(args.out, args.paper)
