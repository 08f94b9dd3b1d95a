"""The headline gap taken apart on the same objects: protocol, scene, pose, lighting, sensor.

A chain of six settings leads from the paper's scenario 1 to its scenario 2, each changing
one thing, so that consecutive accuracies differ by one part and the parts add up to the
whole gap exactly (a telescoping sum):

====  =====================================================================================
A0    scenario 1 as the paper scores it: the network's 70/15/15 split of the turntable views
      (test views are near-duplicates of training views, a few degrees of turntable apart)
A1    the same views, each turntable arc of orientations held out in turn (trained on the
      other arcs): ``protocol`` = A0 - A1
A2    the rig under the studio light, the objects standing upright on the lab table, seen
      from the Kinect's tripod placements: ``scene`` = A1 - A2
A3    the same, the objects dropped (scenario 2's scenes): ``pose`` = A2 - A3
A4    the same drops under the lab's light: ``lighting`` = A3 - A4
A5    the Kinect on the same drops and light (scenario 2): ``sensor`` = A4 - A5
====  =====================================================================================

A2 to A5 share their scenes' seeds (the tripod placements, and A3 to A5 the very drops) and
views; A0 and A1 share their samples. The objects are the unit every setting shares, so
every part's interval is a cluster bootstrap over objects (each object brings all of its
samples in both settings of the part; :func:`part_interval`).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import scipy.stats

from recognition.classifiers import train_classifier
from render.sensors import get_sensor

from ..config import StudyConfig
from ..evaluate import MISSED, Outcome, Samples, cached_evaluation, evaluation_key, scenario2
from ..figures import save
from ..frames import Job
from ..keys import Phase, derived_seed, learning_seeds
from ..markdown import pct
from ..results import StudyResults
from ..samples import samples
from ..section import Context, Section

#: The chain's settings in order, and the part between each and the next.
SETTINGS = ("protocol_split", "heldout_orientations", "upright_lab_table", "dropped", "lab_light", "kinect")
PARTS = ("protocol", "scene", "pose", "lighting", "sensor")
#: Turntable arcs held out in turn for A1 (at most one per orientation). Assumption: four
#: quarter-turn arcs leave most test views 10 or more degrees from any training view while
#: training on three quarters of the data (the paper's split trains on 70%).
ARCS = 4
#: Phases this module plans, per learning seed (``decomposition/<name>/<seed>``).
PHASES = {"upright_lab_table": ("upright", "studio"), "dropped": ("table", "studio"),
          "lab_light": ("table", "lab")}


def jobs(config: StudyConfig) -> dict:
    """The rig's views of the scenario-2 objects for A2 to A4, per learning seed (the same
    seeds, placements and views as scenario 2; A5 is scenario 2 itself)."""
    rig = get_sensor("ycb_rig")
    return {Phase("decomposition", name, s): [Job(kind, (k,), derived_seed(config, 2, s, i), rig, light,
                                                  config.s2_views)
                                              for i, k in enumerate(config.objects)]
            for name, (kind, light) in PHASES.items() for s in range(config.seeds)}


def arcs_of(results: list[dict], orientations: int, arcs: int = ARCS) -> np.ndarray:
    """(n,) int: the turntable arc of every scenario-1 sample, in the order of
    :func:`benchmarks.study.samples.samples` (views camera-major, orientations ascending)."""
    arcs = min(arcs, orientations)
    index = np.concatenate([np.arange(len(r["label"])) % orientations for r in results])
    return index * arcs // orientations


def heldout_orientations(name: str, train: Samples, arcs: np.ndarray, seeds: list[int]) -> Outcome:
    """A1: every arc of turntable orientations predicted by a classifier trained on the
    other arcs (shape + visual), over the learning seeds; the valid samples of the trainable
    classes (those A0's protocol scores). Cached like the other evaluations."""
    keep = train.ok
    X, y, arcs = train.columns("shape+visual")[keep], train.y[keep].astype(str), np.asarray(arcs)[keep]
    out = Outcome([], [], [], unit="object")
    for seed in seeds:
        def compute(seed=seed):
            pred = np.full(len(y), MISSED, dtype=object)
            for a in np.unique(arcs):
                test = arcs == a
                if len(np.unique(y[~test])) < 2:
                    continue  # nothing to learn from: the arc's samples stay errors
                model = train_classifier(name, X[~test], y[~test], random_state=seed)
                pred[test] = model.predict(X[test])
            return {"y_pred": pred.astype(str).tolist()}

        result = cached_evaluation(evaluation_key("heldout", name, seed, X, y, arcs), compute, ("y_pred",))
        pred = np.array(result["y_pred"])
        out.accuracies.append(float(np.mean(pred == y)) if len(y) else float("nan"))
        out.y_true += list(y)
        out.y_pred += list(pred)
        out.groups += list(y)
    return out


def part_interval(before: Outcome, after: Outcome, rng: np.random.Generator, resamples: int,
                  level: float = 0.95) -> dict:
    """mean(before) - mean(after), each the pooled accuracy of its own samples, with a
    percentile bootstrap interval that resamples objects (the true class of a sample): an
    object drawn brings all of its samples in both settings (paired by object)."""
    names = sorted(set(before.y_true) | set(after.y_true))
    tb, cb = _object_totals(before, names)
    ta, ca = _object_totals(after, names)
    estimate = float(tb.sum() / max(cb.sum(), 1) - ta.sum() / max(ca.sum(), 1))
    both = (cb > 0) & (ca > 0)
    if both.sum() < 2:
        return {"difference": estimate, "ci95": [float("nan")] * 2, "unit": "object", "clusters": int(both.sum())}

    def stat(tb, cb, ta, ca, axis=-1):
        return tb.sum(axis) / cb.sum(axis) - ta.sum(axis) / ca.sum(axis)

    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", scipy.stats.DegenerateDataWarning)
        res = scipy.stats.bootstrap((tb[both], cb[both], ta[both], ca[both]), stat, paired=True,
                                    vectorized=True, n_resamples=int(resamples), confidence_level=level,
                                    method="percentile", rng=rng)
    low, high = res.confidence_interval
    return {"difference": estimate, "ci95": [float(low), float(high)], "unit": "object",
            "clusters": int(both.sum())}


def _object_totals(outcome: Outcome, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Correct predictions and samples per object, (k,) float each, in the order of ``names``."""
    truth = np.asarray(outcome.y_true, dtype=str)
    index = np.searchsorted(names, truth)
    correct = outcome.correct()
    return (np.bincount(index, weights=correct, minlength=len(names)).astype(float),
            np.bincount(index, minlength=len(names)).astype(float))


def decompose(outcomes: dict[str, Outcome], rng: np.random.Generator, resamples: int) -> dict:
    """The chain's accuracies and parts from the six settings' outcomes (keys
    :data:`SETTINGS`); the parts sum to ``gap`` = A0 - A5 exactly.

    Returns
    -------
    dict with "accuracy" (setting -> pooled accuracy), "parts" (part -> difference, ci95,
    unit, clusters, share of the gap), "gap", "order".
    """
    missing = [s for s in SETTINGS if s not in outcomes]
    if missing:
        raise ValueError(f"decompose needs the outcomes of every setting {list(SETTINGS)}; missing {missing}")
    accuracy = {s: float(np.mean(outcomes[s].correct())) if outcomes[s].y_true else float("nan")
                for s in SETTINGS}
    gap = accuracy[SETTINGS[0]] - accuracy[SETTINGS[-1]]
    parts = {}
    for part, before, after in zip(PARTS, SETTINGS[:-1], SETTINGS[1:], strict=True):
        p = part_interval(outcomes[before], outcomes[after], rng, resamples)
        p["difference"] = accuracy[before] - accuracy[after]  # pooled, so the parts telescope
        p["share"] = p["difference"] / gap if abs(gap) > 1e-12 else float("nan")
        p["from"], p["to"] = before, after
        parts[part] = p
    return {"accuracy": accuracy, "parts": parts, "gap": gap, "order": list(PARTS),
            "unit": "object", "arcs": ARCS}


def decomposition_section(config: StudyConfig, results, train: Samples, o1: Outcome, o2: Outcome,
                          net: str, rng) -> tuple[dict | None, dict[str, Outcome]]:
    """The matched decomposition of the headline gap (:func:`decompose`, from the main
    classifier's scenario-1 and scenario-2 outcomes ``o1`` and ``o2``) and the rig's outcomes
    on scenario 2's drops for the fixes' recoveries: ``rig_lab`` under its light (A4, the
    sensor part) and ``rig_studio`` under the studio light (A3, lighting and sensor); (None,
    {}) when the study did not plan it."""
    if not config.decomposition or not any(p.section == "decomposition" for p in results):
        return None, {}
    seeds = learning_seeds(config)
    outcomes = {"protocol_split": o1, "kinect": o2}
    for name in PHASES:
        # The rig's jobs extract the baseline column only.
        tests = [samples(results[Phase("decomposition", name, s)]) for s in range(config.seeds)]
        outcomes[name] = scenario2(net, train, tests, "shape+visual", seeds)
    full = samples(results[Phase("scenario1")])
    arcs = arcs_of(results[Phase("scenario1")], config.s1_orientations)
    keep = np.isin(full.y, np.unique(train.y))  # the trainable classes, as ``train`` holds
    outcomes["heldout_orientations"] = heldout_orientations(net, train, arcs[keep], seeds)
    return (decompose(outcomes, rng, config.bootstrap),
            {"rig_lab": outcomes["lab_light"], "rig_studio": outcomes["dropped"]})


def analyse(ctx: Context) -> dict:
    """The decomposition (None when the study did not plan it), from the main classifier's
    Table I outcomes; hands the rig's outcomes on scenario 2's drops on as ``rig_lab`` and
    ``rig_studio`` (neither without a decomposition)."""
    parts, rigs = decomposition_section(ctx.config, ctx.results, ctx.train, ctx.outcomes["scenario1"],
                                        ctx.outcomes["scenario2"], ctx.net, ctx.rng)
    ctx.outcomes.update(rigs)
    return {"decomposition": parts}


PART_MEANING = {
    "protocol": "the paper's 70/15/15 split of near-duplicate turntable views against held-out turntable arcs",
    "scene": "the turntable against the lab table (the rig, studio light, objects upright, tripod views)",
    "pose": "objects standing upright against dropped (the rig, studio light, the same placements)",
    "lighting": "the studio light against the lab's (the rig, the same drops)",
    "sensor": "the rig against the Kinect (the very same drops, views and light)",
}


def markdown(results: dict, figures: dict) -> list[str]:
    """The matched decomposition of the headline gap, first in the report."""
    dec = results.get("decomposition")
    if not dec:
        return []
    acc = dec["accuracy"]
    lines = ["## The gap taken apart", "",
             f"From scenario 1 as the paper scores it ({pct(acc['protocol_split'])}%) to scenario 2 "
             f"({pct(acc['kinect'])}%): {pct(dec['gap'])} points, in five parts that each change one thing "
             "and add up to it exactly. Each part is a difference on the same objects, with a 95% interval "
             "that resamples objects.", "",
             "| part | points [95% object interval] | share of the gap | what changes |", "| --- | --- | --- | --- |"]
    for part in dec["order"]:
        p = dec["parts"][part]
        lo, hi = p["ci95"]
        lines.append(f"| {part} | {pct(p['difference'])} [{pct(lo)}, {pct(hi)}] | {pct(p['share'])}% | "
                     f"{PART_MEANING.get(part, '')} |")
    total = sum(p["difference"] for p in dec["parts"].values())
    lines += ["", f"Sum of the parts: {pct(total)} points (the gap: {pct(dec['gap'])}). Chain of accuracies: "
              + ", ".join(f"{k} {pct(v)}%" for k, v in acc.items()) + "."]
    sensor = dec["parts"].get("sensor", {}).get("difference")
    if sensor is not None and dec["gap"] > 1e-12:
        lines.append(f"Only the sensor part ({pct(sensor)} points, {pct(sensor / dec['gap'])}% of the gap) is "
                     "what a colour or depth fix of the camera can win back; section 4 scores every fix "
                     "against it as well as against the whole gap.")
    if "decomposition" in figures:
        lines += ["", f"![decomposition]({figures['decomposition']})"]
    return lines + [""]


PART_COLOURS = {"protocol": "tab:purple", "scene": "tab:brown", "pose": "tab:olive", "lighting": "tab:cyan",
                "sensor": "tab:red"}


def decomposition_chart(results: dict, path: Path) -> str | None:
    """One stacked bar: the headline gap in its parts (protocol, scene, pose, lighting,
    sensor), each labelled with its points and object interval; None without a decomposition."""
    dec = results.get("decomposition")
    if not dec:
        return None
    fig, ax = plt.subplots(figsize=(10, 2.8))
    left_pos, left_neg = 0.0, 0.0
    for part in dec["order"]:
        p = dec["parts"][part]
        value = 100 * p["difference"]
        left = left_pos if value >= 0 else left_neg
        lo, hi = (100 * v for v in p["ci95"])
        ax.barh(0, value, left=left, color=PART_COLOURS.get(part, "0.5"), edgecolor="white",
                label=f"{part}: {value:.1f} [{lo:.1f}, {hi:.1f}]")
        if value >= 0:
            left_pos += value
        else:
            left_neg += value
    ax.axvline(100 * dec["gap"], color="black", lw=1)
    ax.set_yticks([])
    ax.set_xlabel("accuracy points (the parts add up to the gap, the black line)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0,
              title="part (95% object interval)")  # off the bar
    ax.set_title(f"The headline gap taken apart on the same objects ({100 * dec['gap']:.1f} points)")
    return save(fig, path)


def draw(study: StudyResults, out: Path) -> dict[str, str]:
    """The decomposition's stacked bar, where the study decomposed the gap."""
    chart = decomposition_chart(study.analysis, out / "decomposition.png")
    return {} if chart is None else {"decomposition": chart}


def planned_jobs(config: StudyConfig) -> dict:
    """:func:`jobs` where the config asks for the decomposition, else none."""
    return jobs(config) if config.decomposition else {}


SECTION = Section("decomposition", analyse, jobs=planned_jobs, markdown=markdown, figures=draw, report_rank=10)
