"""Named SPACE configurations: the paper's (the default) and the ones beyond it (issue 28).

A preset is a set of :class:`~spacerl.config.TrainConfig` settings for ``algo="space"``, built per
run from its δ and its initial log std (the task's Table 1 values unless the run sets them): the
KL cap is δ, the baseline's log std the learner's initial one. ``spacerl train --preset NAME``,
``spacerl experiment --preset NAME`` and ``spacerl.train(..., preset=NAME)`` ask for one;
``paper``, the default, is exactly the paper's SPACE. Every other preset is beyond the paper, and
each is one of the candidates that issue 28's selection compares (``spacerl experiment
candidates``, whose methods take their settings from here). docs/algorithms.md gives each
setting's equation and why.

Every preset sets all of :data:`KNOBS`: its parts' values, and TrainConfig's defaults for the
others, so that ``--preset`` on a replayed run (``--config``) gives that preset and
nothing left over from the replayed one. It is not stored with a run: the run's config.json
records the settings it resolved to, which is what its id hashes, resumes and replays.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

from spacerl.config import TaskPreset, TrainConfig
from spacerl.errors import SpaceRLError

#: The settings presets choose between; a preset gives each its own value or TrainConfig's default.
KNOBS = ("baseline_log_std", "divergence", "max_divergence_kl", "hd_rule", "divergence_gradient")

#: The parts a preset is made of: name → (what it sets, from the task's Table 1 preset).
_PARTS: dict[str, Callable[[TaskPreset], dict]] = {
    "sigma": lambda p: {"baseline_log_std": float(p.init_log_std)},
    "mean_kl": lambda p: {"divergence": "mean_kl"},
    "kl_cap": lambda p: {"max_divergence_kl": float(p.delta)},
    "cost_ratio": lambda p: {"hd_rule": "cost_ratio"},
    "jd_growth": lambda p: {"hd_rule": "jd_growth"},
    "geometric": lambda p: {"hd_rule": "geometric"},
    "direct": lambda p: {"divergence_gradient": "direct"},
}


@dataclass(frozen=True)
class Preset:
    """A named SPACE configuration: ``name`` joins its parts with ``+`` (``paper`` has none)."""

    name: str
    summary: str

    @property
    def parts(self) -> tuple[str, ...]:
        return () if self.name == "paper" else tuple(self.name.split("+"))

    @property
    def beyond_paper(self) -> bool:
        return bool(self.parts)

    def settings(self, task_preset: TaskPreset) -> dict:
        """The TrainConfig settings of this preset on a task with Table 1 values ``task_preset``."""
        out: dict = {k: TrainConfig.__dataclass_fields__[k].default for k in KNOBS}
        for part in self.parts:
            out.update(_PARTS[part](task_preset))
        return out


#: Every preset, the paper's first. The candidates of issue 28's selection are all of them.
PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("paper", "the paper's SPACE (the default): nothing beyond Table 1"),
    Preset("sigma", "π_B's log std replaced by the learner's initial one: the baseline guides the means"),
    Preset("mean_kl", "the divergence of the means: the KL with π_B's σ on both sides"),
    Preset("kl_cap", "the divergence projection's own move capped at a KL of δ"),
    Preset("cost_ratio", "h_D rule cost_ratio: + κ·h_D⁰·ρ², ρ = (J_C − h_C)/(|J_C| + |h_C|), free of the cost's "
                         "units"),
    Preset("jd_growth", "h_D rule jd_growth: h_D ← max(h_D, (1 + hd_growth)·J_D) when the rule fires"),
    Preset("cost_ratio+kl_cap", "cost_ratio with the projection's KL capped at δ"),
    Preset("jd_growth+kl_cap", "jd_growth with the projection's KL capped at δ"),
    Preset("jd_growth+sigma", "jd_growth with π_B's log std set to the learner's"),
    Preset("geometric", "h_D rule geometric: h_D × (1 + hd_growth) when the rule fires"),
    Preset("geometric+kl_cap", "geometric with the projection's KL capped at δ"),
    Preset("direct", "a, the divergence's gradient, from the KL term alone: no credit for ending an episode early "
                     "(added 2026-12-18, before any selection run)"),
)}


def get_preset(name: str) -> Preset:
    """The preset called ``name``; an unknown name is a :class:`SpaceRLError` listing the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise SpaceRLError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}") from None


def preset_settings(name: str, task: Any, algo: str = "space", settings: dict | None = None) -> dict:
    """The settings preset ``name`` gives ``algo`` on ``task`` (a task name or id; any other
    environment takes the generic preset's values), for a run whose own ``settings`` may set δ
    and the initial log std. Only SPACE takes a preset beyond the paper's; ``paper`` (the knobs'
    defaults) suits every algorithm."""
    from spacerl.tasks import config_preset, task_name

    preset = get_preset(name)
    if preset.beyond_paper and algo != "space":
        raise SpaceRLError(f"preset {name!r} configures SPACE (--algo space); --algo {algo} takes none")
    table1 = config_preset(task_name(task) if isinstance(task, str) else "")
    own = {k: (settings or {})[k] for k in ("delta", "init_log_std") if (settings or {}).get(k) is not None}
    return preset.settings(dataclasses.replace(table1, **own))
