"""The sensor part of the gap shared out by Shapley values over groups of effects, in situ.

The game: a coalition of effect groups switched on (the Kinect's version of their stages,
every other stage the rig's: :func:`benchmarks.study.effects.hybrid_sensor`) gives the main
classifier's per-view outcomes on the effects phase's scenes under the lab's light (the
Kinect's own scenes and light); v(all groups) is the Kinect itself, v(none) the rig on the
same scenes and light. :func:`jobs` plans one phase ``shapley/<coalition>`` per setting
(2^groups of them); :func:`section` turns their results into the Shapley table with scene
intervals.

Planned by the study's ``attribution`` key: ``"shapley_quick"`` (both presets, the full study's
included) is exact over the four :data:`QUICK_GROUPS` (16 settings of the effects phase's
scenes), ``"shapley"`` (asked for in a configuration) exact over the seven :data:`GROUPS` (128
settings), ``"none"`` plans nothing.
Settings that equal an effects-phase setting (none, everything, one effect alone) are the
same jobs and run once (:func:`benchmarks.study.pool.execute` runs each distinct job once).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..config import StudyConfig
from ..effects import IN_SITU_LIGHTING, hybrid_sensor
from ..evaluate import scenario2
from ..figures import save
from ..frames import Job
from ..keys import Phase, effect_scenes, learning_seeds, per_seed
from ..markdown import pct
from ..results import StudyResults
from ..samples import samples
from ..section import Context, Section
from ..shapley import MAX_EXACT, CachedGame, attribute

#: Twelve effects in seven groups (2^7 = 128 settings for exact values): exposure and white
#: balance alone (the automatic camera, the issue's suspects), the rest of the colour
#: pipeline, raw noise with compression, two groups of depth effects, and the device's
#: resolution (both cameras' intrinsics) with its registration.
GROUPS: dict[str, tuple[str, ...]] = {
    "exposure": ("exposure",),
    "white_balance": ("white_balance",),
    "colour_pipeline": ("illuminant_spectrum", "spectral_sensitivity", "colour_correction", "tone_curve"),
    "noise_compression": ("noise_demosaic", "compression"),
    "depth_noise": ("depth_noise",),
    "dropouts_shadow": ("ir_shadow_dropouts",),
    "resolution_registration": ("resolution", "registration"),
}
#: Four coarser groups (2^4 = 16 settings), what both presets run: the depth camera's effects
#: travel with the device's resolution, which also gives the colour camera its own intrinsics
#: (:func:`benchmarks.study.effects.hybrid_sensor`), hence the group's name.
QUICK_GROUPS: dict[str, tuple[str, ...]] = {
    "exposure": ("exposure",),
    "white_balance": ("white_balance",),
    "colour_noise": ("illuminant_spectrum", "spectral_sensitivity", "colour_correction", "tone_curve",
                     "noise_demosaic", "compression"),
    "depth_and_resolution": ("depth_noise", "ir_shadow_dropouts", "resolution", "registration"),
}
PRESETS = {"shapley": GROUPS, "shapley_quick": QUICK_GROUPS}


def groups_for(config: StudyConfig) -> dict[str, tuple[str, ...]] | None:
    """The groups the config's ``attribution`` names, restricted to the config's effects
    (groups left empty dropped); None for ``"none"`` or fewer than two groups."""
    preset = PRESETS.get(config.attribution)
    if preset is None:
        return None
    groups = {g: tuple(e for e in es if e in config.effects) for g, es in preset.items()}
    groups = {g: es for g, es in groups.items() if es}
    return groups if len(groups) >= 2 else None


def coalition_name(coalition: tuple[str, ...]) -> str:
    """Phase suffix of a coalition of groups: ``none`` or the names joined by ``+``."""
    return "+".join(coalition) or "none"


def effects_of(coalition: tuple[str, ...], groups: dict[str, tuple[str, ...]], order: tuple[str, ...]
               ) -> tuple[str, ...]:
    """The effects of a coalition of groups, in the study's effect order."""
    unknown = sorted(set(coalition) - set(groups))
    if unknown:
        raise ValueError(f"unknown group(s) {unknown}; valid: {sorted(groups)}")
    on = {e for g in coalition for e in groups[g]}
    return tuple(e for e in order if e in on)


def settings(groups: dict[str, tuple[str, ...]] = GROUPS, order: tuple[str, ...] | None = None
             ) -> dict[str, tuple[str, ...]]:
    """Every coalition's phase suffix and its effects (2^len(groups) settings)."""
    order = order or tuple(e for g in groups.values() for e in g)
    names = tuple(groups)
    return {coalition_name(c): effects_of(c, groups, order)
            for k in range(len(names) + 1) for c in itertools.combinations(names, k)}


def jobs(config: StudyConfig, groups: dict[str, tuple[str, ...]] | None = None) -> dict:
    """Jobs of every setting on the effects phase's scenes (same seeds, objects, views, and
    the lab's light); ``groups`` default: those of the config (:func:`groups_for`; nothing
    for ``attribution: none``)."""
    groups = groups_for(config) if groups is None else groups
    if groups is None:
        return {}
    missing = sorted({e for g in groups.values() for e in g} - set(config.effects))
    if missing:
        raise ValueError(f"groups name effects the study does not switch: {missing}")
    return {Phase("shapley", name): [Job("table", (k,), seed, hybrid_sensor(effects), IN_SITU_LIGHTING, views)
                                    for k, seed, views in effect_scenes(config)]
            for name, effects in settings(groups, config.effects).items()}


def section(config: StudyConfig, results: dict, train, net: str, rng: np.random.Generator,
            groups: dict[str, tuple[str, ...]] | None = None, permutations: int = 64) -> dict | None:
    """The Shapley table (shape + visual, the main classifier) from the ``shapley/`` phases,
    or None when the study did not plan them."""
    groups = groups_for(config) if groups is None else groups
    if groups is None or not any(p.section == "shapley" for p in results):
        return None
    seeds = learning_seeds(config)
    outcomes = {}

    def evaluate(coalition):
        # The game wants "on" = lower accuracy shared out as a cost: outcomes are errors.
        phase = Phase("shapley", coalition_name(tuple(g for g in groups if g in coalition)))
        if phase not in results:
            raise ValueError(f"the Shapley game needs phase {str(phase)!r}, which the study did not run")
        tests = [samples(r) for r in per_seed(results[phase], config)]  # each seed on its own drops
        o = scenario2(net, train, tests, "shape+visual", seeds)
        outcomes[phase] = o
        return 1.0 - o.correct()

    game = CachedGame(tuple(groups), evaluate)
    game(0)
    clusters = outcomes[Phase("shapley", "none")].clusters()
    r = attribute(game, clusters, rng=rng, resamples=config.bootstrap, max_exact=MAX_EXACT,
                  permutations=permutations)
    out = r.to_dict()
    out["value"] = "error rate (cost in accuracy)"
    out["accuracy_rig"] = float(outcomes[Phase("shapley", "none")].correct().mean())
    out["groups"] = {g: list(e) for g, e in groups.items()}
    return out


def analyse(ctx: Context) -> dict:
    """The Shapley table (:func:`section`; None where the study did not plan it)."""
    return {"shapley": section(ctx.config, ctx.results, ctx.train, ctx.net, ctx.rng)}


def shapley_md(shapley: dict | None) -> list[str]:
    """The Shapley table of the sensor's effect groups on the Kinect's own scenes and light."""
    if not shapley:
        return []
    lines = ["", f"Shapley attribution ({shapley['method']}, {shapley['evaluations']} settings; the values sum "
             f"to the whole cost, {pct(shapley['total'])} points; 95% interval over {shapley['unit']}s):", "",
             "| group | Shapley (points) | alone | leave one out |", "| --- | --- | --- | --- |"]
    for group, row in sorted(shapley["players"].items(), key=lambda kv: -kv[1]["shapley"]):
        lo, hi = row["ci95"]
        lines.append(f"| {group} | {pct(row['shapley'])} [{pct(lo)}, {pct(hi)}] | {pct(row['alone'])} | "
                     f"{pct(row['leave_one_out'])} |")
    return lines


def markdown(results: dict, figures: dict[str, str]) -> list[str]:
    """The Shapley table and its chart, where computed, then the waterfall of the sensor's cost."""
    lines = shapley_md(results.get("shapley"))
    if "shapley" in figures:
        lines += ["", f"![shapley]({figures['shapley']})"]
    return lines + ["", f"![waterfall]({figures['waterfall']})"]


def waterfall_chart(results: dict, path: Path) -> str:
    """From the rig to the Kinect on the Kinect's scenes and light: the Shapley values as
    steps (largest cost first), which add up to the whole sensor cost; without a Shapley
    table, each effect's cost alone (which need not add up: effects interact)."""
    eff, shapley = results["effects"], results.get("shapley")
    if shapley:
        rows = sorted(shapley["players"].items(), key=lambda kv: -kv[1]["shapley"])
        names = [g for g, _ in rows]
        steps = -np.array([r["shapley"] for _, r in rows]) * 100
        start = 100 * shapley.get("accuracy_rig", eff["baseline"])
        title = ("Where the sensor's cost goes: Shapley values of the effect groups\n"
                 "(the rig on the Kinect's scenes and light, to the Kinect: steps add up)")
    else:
        names = sorted(eff["cost_alone"], key=lambda e: -eff["cost_alone"][e])
        steps = -np.array([eff["cost_alone"][e] for e in names]) * 100
        start = 100 * eff["baseline"]
        title = ("Each Kinect effect switched on alone over the rig (Kinect's scenes and light)\n"
                 "(costs alone: they need not add up, effects interact)")
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.bar(0, start, color="tab:blue")
    level = start
    for i, d in enumerate(steps, start=1):
        bottom = level if shapley else start
        ax.bar(i, d, bottom=bottom, color="tab:red" if d < 0 else "tab:green")
        level = level + d
    if shapley:
        ax.bar(len(steps) + 1, level, color="tab:orange")
        names = names + ["kinect"]
    ax.set_xticks(range(len(names) + 1), ["rig"] + names, rotation=35, ha="right", fontsize=8)
    ax.set_ylabel("accuracy (%)")
    ax.set_ylim(0, 105)
    ax.set_title(title)
    return save(fig, path)


def shapley_chart(results: dict, path: Path) -> str | None:
    """Waterfall of the Shapley values from the rig to the Kinect on the same scenes, with
    each group's interval; None when the study did not compute them."""
    shapley = results.get("shapley")
    if not shapley:
        return None
    rows = sorted(shapley["players"].items(), key=lambda kv: -kv[1]["shapley"])
    names = [g for g, _ in rows]
    values = np.array([r["shapley"] for _, r in rows]) * 100
    ci = np.array([r["ci95"] for _, r in rows]) * 100
    start = np.concatenate([[0.0], np.cumsum(values)[:-1]])
    fig, ax = plt.subplots(figsize=(9, 0.4 * len(names) + 1.8))
    y = np.arange(len(names))
    ax.barh(y, values, left=start, color=np.where(values > 0, "tab:red", "tab:green"))
    ax.errorbar(start + values, y, xerr=[values - ci[:, 0], ci[:, 1] - values], fmt="none", ecolor="black",
                capsize=2, lw=0.8)
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlabel("accuracy cost (points), summing to the whole sensor cost")
    ax.set_title(f"Shapley attribution of the sensor's cost ({pct_points(shapley['total'])} points, "
                 f"{shapley['method']})")
    return save(fig, path)


def pct_points(x: float) -> str:
    return f"{100 * x:.1f}"


def draw(study: StudyResults, out: Path) -> dict[str, str]:
    """The waterfall of the sensor's cost, and the Shapley chart where the study computed it."""
    figures = {"waterfall": waterfall_chart(study.analysis, out / "gap_waterfall.png")}
    if (chart := shapley_chart(study.analysis, out / "shapley.png")) is not None:
        figures["shapley"] = chart
    return figures


SECTION = Section("shapley", analyse, jobs=jobs, markdown=markdown, figures=draw, report_rank=40)
