"""Which colour fix wins back how much: every fix of the config on the main sensor's scenario-2
scenes (shape + visual, the main classifier), its share of the gap recovered and of the part
of it the fix aims at; the best fix chosen on validation scenes and every figure of it scored
on the test scenes, with each other fix compared with it there (Holm's adjustment); and the
in-scene calibration the ``ccm_*`` fixes and the augmentation are fitted on.

A calibration has a row per target light (:data:`benchmarks.study.calibration.CCM_TARGETS`):
fitted onto the rig's view of the chart under the lab's light it aims at the sensor part (the
rig against the Kinect on the same drops and light, the decomposition's A4), under the studio
light at the lighting and sensor parts together (the rig under the studio light on the same
drops, A3, against the Kinect). Every row reports both shares.

The fixes' columns are extracted by scenario 1 and 2's jobs: this section plans none of its
own. Each fix of the config draws its row's intervals from the analysis' shared stream, one
row per fix (a calibration's first target); what the section adds beyond that (the other
targets' rows, the lighting + sensor shares, the best fix's test-scene figures but its gap
share, the comparisons) draws from its own stream (:data:`OWN_KEY`), so that the number of
targets and comparisons leaves the sections after this one, which draw from the shared
stream, as they are."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..calibration import CCM_TARGETS
from ..config import StudyConfig
from ..evaluate import Outcome, paired_change, recovered_interval, scenario1, scenario2
from ..figures import save
from ..keys import Phase, ccm_suffix, learning_seeds, test_fixes, train_fixes
from ..markdown import cell, pct
from ..results import StudyResults
from ..samples import samples, trainable
from ..section import Context, Section
from ..stats import cluster_bootstrap, cluster_split, paired_comparisons, paired_ratio, recovery

#: Key of the validation/test split's random stream under the master seed (its own stream:
#: the split does not move when the bootstrap draws more or fewer resamples).
SPLIT_KEY = 11
#: Key of the section's own random stream under the master seed (see the module notes).
OWN_KEY = 12
#: The parts a fix's recovery is measured against, by results key: the rig's outcome that
#: closes the part (a key of the analysis' outcomes) and what the part is.
PARTS = {"sensor_recovered": ("rig_lab", "the sensor part (the rig under the lab light against the Kinect)"),
         "lighting_sensor_recovered": ("rig_studio", "the lighting and sensor parts (the rig under the studio "
                                                     "light against the Kinect)")}
#: The rig's view a calibration row is fitted onto, by target light.
TARGET_NAMES = {"lab": "the rig under the lab light", "studio": "the rig under the studio light"}


def row_name(fix: str, light: str | None = None) -> str:
    """The name of a fix's row: the fix, and for a calibration its target light
    (``ccm_cheung@lab``)."""
    return fix if light is None else f"{fix}@{light}"


def fix_rows(config: StudyConfig, results, net: str) -> dict[str, dict]:
    """Each row's outcomes on the main sensor, by :func:`row_name`: ``o1`` (scenario 1) and
    ``o2`` (scenario 2), ``target`` (a calibration's target light, else None) and ``primary``
    (the row a fix of the config draws from the shared stream)."""
    sensor = config.s2_sensors[0]
    seeds = learning_seeds(config)
    train_cols = {f: i for i, f in enumerate(train_fixes(config))}
    test_cols = {f: i for i, f in enumerate(test_fixes(config, sensor, 0))}  # every seed: this order
    rows = {}
    for fix in config.fixes:
        if fix == "augmentation":
            train = trainable(samples(results[Phase("scenario1")], train_cols["none"], augmented=True))[0]
        else:
            train = trainable(samples(results[Phase("scenario1")], train_cols.get(fix, train_cols["none"])))[0]
        o1 = scenario1(net, train, "shape+visual", seeds)
        targets = CCM_TARGETS if fix.startswith("ccm_") else (None,)
        for i, light in enumerate(targets):
            column = ("none" if fix == "augmentation" else fix if light is None
                      else f"{fix}@{ccm_suffix(sensor, 0, light)}")
            tests = [samples(results[Phase("scenario2", sensor, s)], test_cols[column]) for s in range(config.seeds)]
            rows[row_name(fix, light)] = {"o1": o1, "o2": scenario2(net, train, tests, "shape+visual", seeds),
                                          "target": light, "primary": i == 0}
    return rows


def fixes_section(config: StudyConfig, results, net: str, rng, rigs: dict | None = None,
                  own: np.random.Generator | None = None) -> tuple[dict, dict | None]:
    """For each row (:func:`fix_rows`): scenario-1 and scenario-2 accuracy (main sensor, shape +
    visual), the share of the gap it recovers and the change against none, with intervals;
    with ``rigs`` (the analysis' outcomes ``rig_lab`` and ``rig_studio``) also the share of
    each part of :data:`PARTS` it recovers; and the best fix chosen on validation scenes and
    scored on the test scenes (:func:`fix_selection`). ``own``: the section's own stream
    (default :func:`own_rng`)."""
    rigs = rigs or {}
    own = own_rng(config) if own is None else own
    rows = fix_rows(config, results, net)
    base = rows["none"]  # the config always holds the baseline
    s1_base = float(np.mean(base["o1"].accuracies))
    out = {}
    for name, r in rows.items():
        stream = rng if r["primary"] else own
        point, lo, hi = recovered_interval(base["o2"], r["o2"], s1_base, stream, config.bootstrap)
        out[name] = {"scenario1": r["o1"].summary(stream, config.bootstrap),
                     "scenario2": r["o2"].summary(stream, config.bootstrap),
                     "gap_recovered": {"share": point, "ci95": [lo, hi], "unit": base["o2"].unit},
                     "change": paired_change(base["o2"], r["o2"], stream, config.bootstrap)}
        if r["target"] is not None:
            out[name]["target"] = {"sensor": "ycb_rig", "lighting": r["target"]}
        for key, (rig, _) in PARTS.items():
            if rigs.get(rig) is not None:  # the sensor share on the row's stream, the other on its own
                out[name][key] = part_recovery(base["o2"], r["o2"], rigs[rig],
                                               stream if key == "sensor_recovered" else own, config.bootstrap)
    return out, fix_selection(rows, s1_base, rng, config.bootstrap, split_rng(config), rigs, own)


def split_rng(config: StudyConfig) -> np.random.Generator:
    """The random stream of the fix selection's validation/test split: the master seed and
    :data:`SPLIT_KEY`, apart from the bootstrap's stream."""
    return np.random.default_rng([config.seed, SPLIT_KEY])


def own_rng(config: StudyConfig) -> np.random.Generator:
    """The section's own random stream: the master seed and :data:`OWN_KEY`."""
    return np.random.default_rng([config.seed, OWN_KEY])


def part_recovery(base: Outcome, fixed: Outcome, rig: Outcome, rng, resamples: int,
                  keep: np.ndarray | None = None) -> dict:
    """Share of a part (the rig's outcome ``rig`` against the Kinect's ``base``, on the same
    samples) that a fix wins back: (fixed - base) / (rig - base), all three resampled together
    by scene; ``part``: rig - base, the points to win back. ``keep`` (n,) bool: only those
    samples (default all)."""
    b, f, r = base.correct(), fixed.correct(), rig.correct()
    if not len(b) == len(f) == len(r) or len(b) == 0:
        return {"share": float("nan"), "ci95": [float("nan")] * 2, "unit": base.unit, "part": float("nan")}
    keep = np.ones(len(b), bool) if keep is None else np.asarray(keep, bool)
    b, f, r = b[keep], f[keep], r[keep]
    i = paired_ratio(b, f, b, r, base.clusters()[keep], rng=rng, resamples=resamples, unit=base.unit)
    return {"share": i.estimate, "ci95": [i.low, i.high], "unit": i.unit, "part": float(r.mean() - b.mean())}


def fix_selection(rows: dict, s1_accuracy: float, rng, resamples: int,
                  split: np.random.Generator | None = None, rigs: dict | None = None,
                  own: np.random.Generator | None = None, level: float = 0.95) -> dict | None:
    """The best fix chosen on validation scenes and every figure of it reported on the test
    scenes only; None with fewer than two scenes or no fix but the baseline.

    The validation scenes are a random half of each object's scenario-2 scenes (rounded: of
    three scenes two), drawn from ``split``, the split's own stream (default ``rng``); the
    best row is the one most accurate on them. On the test scenes: its accuracy (with an
    interval), the gap share it recovers (from ``rng``), the shares of the parts of
    :data:`PARTS` it recovers (with ``rigs``), and every other row (the baseline included)
    against it, paired on the same resampled test scenes, with Holm's adjustment over the
    comparisons (:func:`benchmarks.study.stats.paired_comparisons`); those from ``own``
    (default ``rng``). Nothing reported depends on the validation scenes' outcomes but the
    choice itself.
    """
    rigs = rigs or {}
    own = rng if own is None else own
    base = rows["none"]["o2"]
    clusters, truth = base.clusters(), np.array(base.y_true)
    validation = cluster_split(clusters, truth, rng if split is None else split)
    candidates = [f for f in rows if f != "none"]
    if not candidates or validation.all() or not validation.any():
        return None
    score = {f: float(rows[f]["o2"].correct()[validation].mean()) for f in candidates}
    best = max(candidates, key=score.get)
    test = ~validation
    b, f = base.correct()[test], rows[best]["o2"].correct()[test]
    r = recovery(b, f, clusters[test], s1_accuracy, rng=rng, resamples=resamples, unit=base.unit)
    n_val, n_test = (int(len(np.unique(clusters[m]))) for m in (validation, test))
    acc = cluster_bootstrap(f, clusters[test], rng=own, resamples=resamples, unit=base.unit)
    out = {"best": best, "chosen_on": "validation scenes", "validation_accuracy": score[best],
           "validation_scenes": n_val, "validation_scene_ids": sorted(np.unique(clusters[validation]).tolist()),
           "test_scenes": n_test, "split": f"{n_val} validation / {n_test} test scenes",
           "test_accuracy_none": float(b.mean()), "test_accuracy": float(f.mean()),
           "test_accuracy_ci95": [acc.low, acc.high],
           "test_recovered": {"share": r.estimate, "ci95": [r.low, r.high], "unit": r.unit}}
    for key, (rig, meaning) in PARTS.items():
        if rigs.get(rig) is not None:
            out[f"test_{key}"] = {**part_recovery(base, rows[best]["o2"], rigs[rig], own, resamples, test),
                                  "against": meaning}
    out["comparisons"] = compare_with_best(rows, best, test, own, resamples, level)
    return out


def compare_with_best(rows: dict, best: str, keep: np.ndarray, rng, resamples: int, level: float = 0.95) -> dict:
    """Every row against ``best`` on the samples ``keep`` (n,) bool (the test scenes), paired on
    the same resampled scenes (:func:`benchmarks.study.stats.paired_comparisons`, Holm's
    adjustment over the comparisons): per row the difference (row - best, points as a share),
    its unadjusted interval, p and Holm's p, and whether it is resolved (Holm's p below
    1 - ``level``); the rows resolved and not resolved; the smallest p the resamples give."""
    names = list(rows)
    base = rows["none"]["o2"]
    values = np.stack([rows[n]["o2"].correct()[keep] for n in names], axis=1)
    c = paired_comparisons(values, base.clusters()[keep], names.index(best), rng=rng, resamples=resamples,
                           level=level, unit=base.unit)
    others = [i for i, n in enumerate(names) if n != best]
    table = {names[i]: {"difference": float(c.difference[i]), "ci95": [float(c.low[i]), float(c.high[i])],
                        "p": float(c.p[i]), "p_holm": float(c.p_holm[i]), "resolved": bool(c.resolved[i])}
             for i in others}
    return {"against": best, "method": "paired cluster bootstrap over test scenes, Holm's adjustment",
            "unit": c.unit, "clusters": c.clusters, "resamples": c.resamples, "level": level,
            "comparisons": len(others), "smallest_p": 2 / (c.resamples + 1), "rows": table,
            "resolved": [n for n in table if table[n]["resolved"]],
            "not_resolved": [n for n in table if not table[n]["resolved"]]}


def analyse(ctx: Context) -> dict:
    """Every fix's row and the fix selection (:func:`fixes_section`), the latter with its
    split's seed."""
    rigs = {rig: ctx.outcomes.get(rig) for rig, _ in PARTS.values()}
    fixes, selection = fixes_section(ctx.config, ctx.results, ctx.net, ctx.rng, rigs)
    if selection is not None:
        selection["split_seed"] = [ctx.config.seed, SPLIT_KEY]
    return {"fixes": fixes, "fix_selection": selection}


def _gain(log_value: float) -> str:
    return f"x{math.exp(log_value):.2f}"


def _residuals(frame: dict) -> str:
    """The 3x3 fit's residual onto each target ("lab 1.2%; studio 2.3%"), or onto the one."""
    targets = frame.get("targets")
    if not targets:
        return f"{pct(frame['fit_residual_after_chain'])}%"
    return "; ".join(f"{light} {pct(t['fit_residual_after_chain'])}%" for light, t in targets.items())


def calibration_md(results: dict, figures: dict) -> list[str]:
    """Where the calibration chart stood and what it measured: per Kinect and seed the chart in
    the scene, its patches' pixels, the shift to the rig's view; the augmentation's span beside
    the largest shift; the linearity of the simulated camera responses (Mallett 2019)."""
    cal = results.get("calibration")
    if not cal:
        return []
    place = cal["placement"]
    lines = ["", f"**The chart is in the scene.** The ColorChecker calibration (`ccm_*` rows) is fitted on a "
             f"24-patch chart {place['where']}. It leans back {place['lean_deg']:.0f} degrees, facing the "
             "camera, and is seen through the full sensor chain (automatic exposure and white balance meter the "
             f"frame with the chart in it); the objects' own scenario-2 frames are rendered "
             f"{place.get('objects_frames', 'without the chart')}. The rig sees the same scene from the same pose "
             f"under each calibration target's light ({', '.join(place.get('ccm_targets', [place['target_lighting']]))}"
             f"; the shift below is against the {place['target_lighting']} light, the one the augmentation "
             "spans). Each patch's pixels come from the render (where the "
             f"pixel's ray meets the chart's plane at the rendered depth), eroded by {place['patch_margin_px']} px "
             f"and averaged in linear RGB; patches with fewer than {place['min_patch_px']} px in either view are "
             "left out of the fit.", "",
             "| sensor / seed | chart centre (m) | camera distance (m) | patches used | "
             "pixels per patch (min-max; rig) | shift to the rig: brightness, R G B chroma "
             "| 3x3 fit residual after the chains, by target |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, f in cal["frames"].items():
        px, rig = f["patch_pixels"], f["rig_patch_pixels"]
        sh = f["shift"]
        centre = ", ".join(f"{v:.3f}" for v in f["chart_centre_m"])
        lines.append(f"| {name} | {centre} | {f['camera_distance_m']:.2f} | {f['patches_used']} of 24 | "
                     f"{min(px)}-{max(px)}; {min(rig)}-{max(rig)} | "
                     f"{_gain(sh['brightness'])}, {' '.join(_gain(v) for v in sh['chroma'])} | "
                     f"{_residuals(f)} |")
    span = cal.get("augmentation_span")
    if span:
        z = span["z95"]
        b, c = span["brightness_sigma"], span["gain_sigma"]
        inside = z * b >= span["covers"]["brightness"] and z * c >= span["covers"]["chroma"]
        lines += ["", f"Augmentation (`augmentation` row) spans the measured shift: brightness and per-channel gains "
                  f"log-normal in linear RGB with standard deviations {b:.2f} and {c:.2f}, so 95% of its copies lie "
                  f"within brightness {_gain(-z * b)} to {_gain(z * b)} and channel gains {_gain(-z * c)} to "
                  f"{_gain(z * c)}; the largest measured shift (Kinect against rig on the in-scene chart's neutral "
                  f"patches, every sensor and seed) is brightness x{span['covers']['brightness_gain']:.2f} and a "
                  f"channel x{span['covers']['chroma_gain']:.2f} over the brightness: "
                  + ("inside the span" if inside else "**outside the span**")
                  + f" (the span was set so that {span['margin']:.2f} x the shift reaches its 95% edge)."]
    lin = cal.get("spectral_linearity")
    if lin:
        parts = "; ".join(f"`{s}` ({v['source']['illuminant']}, {v['source']['camera']}) against the rig "
                          f"({v['target']['illuminant']}, {v['target']['camera']}): {v['in_scene']:.1e}, against "
                          f"{100 * v['measured_reflectances']:.1f}% with the chart's measured spectra"
                          for s, v in lin.items())
        lines += ["", "The spectral recovery (Mallett and Yuksel 2019) makes every simulated camera response "
                  "linear in RGB: a surface's spectrum is a linear combination of three basis spectra weighted by its "
                  "linear sRGB, so a change of illuminant or of camera sensitivities is an exact 3x3 map, which a "
                  "linear-space matrix undoes completely. Measured before the non-linear stages (the relative "
                  f"residual of the best 3x3 fit between the two sensors' raw responses to the 24 patches): {parts}. "
                  "Real surfaces are not so kind (metamerism), so the illuminant and sensitivity effects here are "
                  "idealised; the calibration's residual after the chains holds the non-linear stages (clipping, tone "
                  "curve), noise and the lab light's uneven shading over the chart."]
    if "calibration" in figures:
        lines += ["", f"![calibration frames]({figures['calibration']})"]
    return lines


def _share(r: dict | None, unit: str = "") -> str:
    """"x [lo, hi]" of a share in percent (``unit`` after x), "-" where there is none."""
    if not r or r["share"] != r["share"]:
        return "-"
    return f"{pct(r['share'])}{unit} [{pct(r['ci95'][0])}, {pct(r['ci95'][1])}]"


def sensor_share(selection: dict | None) -> str:
    """"; on the same test scenes it recovers x% [lo, hi] of the sensor part ..." from the fix
    selection's test-scene figures, when the decomposition ran."""
    if not selection:
        return ""
    parts = [f"{_share(selection[f'test_{key}'], '%')} of {meaning}" for key, (_, meaning) in PARTS.items()
             if selection.get(f"test_{key}") and selection[f"test_{key}"]["share"] == selection[f"test_{key}"]["share"]]
    return "; on the same test scenes it recovers " + " and ".join(parts) if parts else ""


def target_text(row: dict) -> str:
    """The target a row's calibration was fitted onto, "-" for a fix without one."""
    return TARGET_NAMES.get(row.get("target", {}).get("lighting"), "-")


def markdown(results: dict, figures: dict[str, str]) -> list[str]:
    """Section 4 of the report: the fixes' table, the best fix on the test scenes and the
    comparisons with it, the calibration chart's record, the chart."""
    fixes = results["fixes"]
    scenes = fixes["none"]["scenario2"].get("clusters")
    lines = ["", "## 4. Colour fixes", "",
             f"Every row on every scenario-2 scene ({scenes} scenes of the main sensor, shape + visual). A "
             "calibration (`ccm_*`) has a row per target: fitted onto the rig's view of the in-scene chart under "
             "the lab light it aims at the **sensor part** (the rig under the lab light against the Kinect, on the "
             "same drops), under the studio light at the **lighting and sensor parts** together (the rig under the "
             "studio light against the Kinect). Every row reports its share of both; a fix recovers more than "
             "100% of a part where it also undoes some of another.", "",
             "| fix | calibration target | scenario 1 | scenario 2 | change against none (points, paired scene "
             "interval) | gap recovered (%) | sensor part recovered (%; against the rig under the lab light) "
             "| lighting + sensor recovered (%; against the rig under the studio light) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for fix, row in fixes.items():
        c = row.get("change", {"difference": float("nan"), "ci95": [float("nan")] * 2})
        lines.append(f"| {fix} | {target_text(row)} | {cell(row['scenario1'])} | {cell(row['scenario2'])} | "
                     f"{pct(c['difference'])} [{pct(c['ci95'][0])}, {pct(c['ci95'][1])}] | "
                     f"{_share(row['gap_recovered'])} | {_share(row.get('sensor_recovered'))} | "
                     f"{_share(row.get('lighting_sensor_recovered'))} |")
    lines += selection_md(results.get("fix_selection"))
    lines += calibration_md(results, figures)
    return lines + ["", f"![fixes]({figures['fixes']})"]


def selection_md(sel: dict | None) -> list[str]:
    """The best fix's test-scene figures and the comparisons of every row with it."""
    if not sel:
        return []
    lines = ["", f"**The best fix, on test scenes only.** `{sel['best']}` is the most accurate on the validation "
             f"scenes ({pct(sel['validation_accuracy'])}%; the split: {sel['split']}, each object's scenes "
             f"shared out at random). On the {sel['test_scenes']} test scenes it reaches "
             f"{pct(sel['test_accuracy'])}% [{pct(sel['test_accuracy_ci95'][0])}, "
             f"{pct(sel['test_accuracy_ci95'][1])}] (no fix there: {pct(sel['test_accuracy_none'])}%) and "
             f"recovers {_share(sel['test_recovered'], '%')} of the gap" + sensor_share(sel) + "."]
    comp = sel.get("comparisons")
    if not comp or not comp["rows"]:
        return lines
    lines += ["", f"Each row against `{comp['against']}` on the same test scenes ({comp['clusters']} scenes "
              f"resampled together for both, {comp['resamples']} resamples; p two-sided, adjusted with Holm's method "
              f"over the {comp['comparisons']} comparisons):", "",
              f"| fix | against `{comp['against']}` (points) | 95% interval | p | Holm-adjusted p | resolved |",
              "| --- | --- | --- | --- | --- | --- |"]
    for name, r in comp["rows"].items():
        lines.append(f"| {name} | {pct(r['difference'])} | [{pct(r['ci95'][0])}, {pct(r['ci95'][1])}] | "
                     f"{r['p']:.3f} | {r['p_holm']:.3f} | {'yes' if r['resolved'] else 'no'} |")
    alpha = 1 - comp["level"]
    if comp["resolved"]:
        resolved = ", ".join(f"`{n}`" for n in comp["resolved"])
        lines += ["", f"The run resolves the differences from `{comp['against']}` (Holm-adjusted p below {alpha:.2f}) "
                  f"of {resolved}; it cannot resolve those of the other {len(comp['not_resolved'])} rows, which on "
                  "these test scenes are not shown to differ from the best."]
    else:
        lines += ["", f"The run resolves none of the {comp['comparisons']} differences from `{comp['against']}` "
                  f"(no Holm-adjusted p below {alpha:.2f}): on these test scenes no row is shown to differ from "
                  "the best."]
    if comp["smallest_p"] * comp["comparisons"] >= alpha:
        lines.append(f"With {comp['resamples']} resamples the smallest p is {comp['smallest_p']:.4f}, so Holm's "
                     f"adjustment over {comp['comparisons']} comparisons cannot fall below {alpha:.2f}: no "
                     "difference can be resolved at this size (more resamples, `bootstrap`, lift that floor).")
    return lines


def fixes_chart(results: dict, path: Path) -> str:
    """Scenario-2 accuracy per colour fix with 95% intervals, against scenario 1."""
    fixes = results["fixes"]
    names = list(fixes)
    s2 = np.array([fixes[f]["scenario2"]["accuracy"] for f in names]) * 100
    ci = np.array([fixes[f]["scenario2"]["ci95"] for f in names]) * 100
    s1 = np.array([fixes[f]["scenario1"]["accuracy"] for f in names]) * 100
    fig, ax = plt.subplots(figsize=(8, 0.35 * len(names) + 1.5))
    y = np.arange(len(names))
    ax.barh(y, s2, xerr=[s2 - ci[:, 0], ci[:, 1] - s2], color="tab:orange", capsize=2, label="scenario 2")
    ax.scatter(s1, y, color="tab:blue", zorder=5, label="scenario 1")
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlim(0, 105)
    ax.set_xlabel("accuracy (%)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)  # off the bars
    ax.set_title("Which colour fix wins back how much (95% scene intervals)")
    return save(fig, path)


def calibration_chart(frames: dict, path: Path) -> str:
    """The in-scene calibration frames of the first seed: per Kinect its frame, the rig's view
    of the same scene, and the Kinect's chart enlarged, the eroded patch pixels that were
    averaged outlined in white."""
    first = {sensor: pair for (sensor, seed), pair in frames.items() if seed == 0}
    fig, axes = plt.subplots(len(first), 3, figsize=(12, 3.3 * len(first)), squeeze=False,
                             gridspec_kw={"width_ratios": [4, 4, 3]})
    for r, (sensor, pair) in enumerate(first.items()):
        views = [(sensor, "lab light", pair[0]), ("ycb_rig", "studio light", pair[1])]
        for c, (who, light, view) in enumerate(views):
            pixels = np.asarray(view["pixels"])
            _show_chart(axes[r, c], view, f"{who} ({light}), chart in the scene\n"
                        f"{int((pixels > 0).sum())} of 24 patches seen, {pixels.min()}-{pixels.max()} px each")
        index = np.asarray(pair[0]["index"])
        rows, cols = np.nonzero(index >= 0)
        pad = max(4, (rows.max() - rows.min()) // 6) if len(rows) else 0
        _show_chart(axes[r, 2], pair[0], f"{sensor}: the chart enlarged")
        if len(rows):
            axes[r, 2].set_xlim(cols.min() - pad, cols.max() + pad)
            axes[r, 2].set_ylim(rows.max() + pad, rows.min() - pad)
    return save(fig, path)


def _show_chart(ax, view: dict, title: str) -> None:
    ax.imshow(view["rgb"])
    ax.contour(np.asarray(view["index"]) >= 0, levels=[0.5], colors="white", linewidths=0.6)
    ax.set_title(title, fontsize=8)
    ax.set_axis_off()


def draw(study: StudyResults, out: Path) -> dict[str, str]:
    """The fixes chart and the calibration frames."""
    return {"fixes": fixes_chart(study.analysis, out / "fixes.png"),
            "calibration": calibration_chart(study.calibration_frames, out / "calibration.png")}


SECTION = Section("fixes", analyse, markdown=markdown, figures=draw, report_rank=50)
