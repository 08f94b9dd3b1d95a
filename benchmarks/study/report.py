"""``report.md``: the tables, the figures, a reading of the results, the configuration."""

from __future__ import annotations

import json
import math

from .config import FEATURE_SETS
from .effects import GEOMETRY_EFFECTS


def pct(x: float) -> str:
    """A share as a percentage with one decimal (the format of every number in the report)."""
    return "n/a" if x is None or x != x else f"{100 * x:.1f}"


def cell(summary: dict) -> str:
    """Accuracy [95% bootstrap interval], then +- the standard deviation over seeds when
    there are several."""
    lo, hi = summary["ci95"]
    text = f"{pct(summary['accuracy'])} [{pct(lo)}, {pct(hi)}]"
    seeds = summary.get("seeds", {})
    if seeds.get("seeds", 1) > 1:
        text += f" ±{pct(seeds['std'])}"
    return text


def table_one_md(results: dict, sensor: str) -> list[str]:
    table = results["table1"][sensor]
    head = "| classifier | " + " | ".join(f"S1 {fs}" for fs in FEATURE_SETS) + " | " + \
        " | ".join(f"S2 {fs}" for fs in FEATURE_SETS) + " |"
    lines = [head, "|" + " --- |" * 7]
    for name, row in table.items():
        cells = [cell(row[fs]["scenario1"]) for fs in FEATURE_SETS] + \
                [cell(row[fs]["scenario2"]) for fs in FEATURE_SETS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    paper = results["paper"]
    label = "paper (network)" if paper_set(results) else "paper (network, its 20 classes)"
    lines.append(f"| {label} | " + " | ".join(f"{paper['scenario1'][fs]:.1f}" for fs in FEATURE_SETS)
                 + " | " + " | ".join(f"{paper['scenario2'][fs]:.1f}" for fs in FEATURE_SETS) + " |")
    return lines


def headline(results: dict) -> dict:
    """The figures a reader cites: main classifier, shape + visual, main sensor."""
    row = results["table1"][results["main_sensor"]][results["main_classifier"]]["shape+visual"]
    s1, s2 = row["scenario1"]["accuracy"], row["scenario2"]["accuracy"]
    selection = results.get("fix_selection")
    if selection:  # chosen on validation scenes, scored on the test scenes
        return {"scenario1": s1, "scenario2": s2, "gap": s1 - s2, "best_fix": selection["best"],
                "best_fix_scenario2": selection["test_accuracy"], "chosen_on": "validation scenes",
                "best_fix_baseline": selection["test_accuracy_none"],
                "best_fix_recovered": selection["test_recovered"]["share"],
                "best_fix_ci95": selection["test_recovered"]["ci95"]}
    fixes = {k: v for k, v in results["fixes"].items() if k != "none"}
    best = max(fixes, key=lambda k: fixes[k]["scenario2"]["accuracy"]) if fixes else "none"
    return {"scenario1": s1, "scenario2": s2, "gap": s1 - s2, "best_fix": best,
            "best_fix_scenario2": results["fixes"][best]["scenario2"]["accuracy"], "chosen_on": "test scenes",
            "best_fix_baseline": s2, "best_fix_recovered": results["fixes"][best]["gap_recovered"]["share"],
            "best_fix_ci95": results["fixes"][best]["gap_recovered"]["ci95"]}


def paper_set(results: dict) -> bool:
    """Whether the run's classes are the paper's 20 (results without a class record: yes)."""
    return results.get("classes", {}).get("class_set", {}).get("is_paper_set", True)


def _compare(ours: float, paper_pct: float, comparable: bool = True) -> str:
    if not comparable:
        return f"{pct(ours)}%"
    diff = 100 * ours - paper_pct
    if abs(diff) < 3:
        return f"{pct(ours)}% (paper {paper_pct:.1f}%, within 3 points)"
    return f"{pct(ours)}% (paper {paper_pct:.1f}%, {abs(diff):.1f} points {'higher' if diff > 0 else 'lower'})"


def reading(results: dict, h: dict, meta: dict | None = None) -> list[str]:
    """A short plain-language reading, generated from the numbers: what we measured, and
    where and why it differs from the paper."""
    meta = meta or {}
    paper = results["paper"]
    row = results["table1"][results["main_sensor"]][results["main_classifier"]]
    acc = {(sc, fs): row[fs][sc]["accuracy"] for fs in FEATURE_SETS for sc in ("scenario1", "scenario2")}
    costs = results["effects"]["cost_alone"]
    worst = max(costs, key=costs.get) if costs else None
    paper_gap = paper["scenario1"]["shape+visual"] - paper["scenario2"]["shape+visual"]
    samples = results["samples"]
    n1 = samples.get("scenario1_trained", samples["scenario1"])
    same = paper_set(results)

    def cmp(sc: str, fs: str) -> str:
        return _compare(acc[(sc, fs)], paper[sc][fs], same)

    lines = [
        f"- Scenario 1 ({results['main_classifier']}, shape + visual): {cmp('scenario1', 'shape+visual')}; "
        f"scenario 2 ({results['main_sensor']}): {cmp('scenario2', 'shape+visual')}. "
        f"The gap is {pct(h['gap'])} points" + (f" (paper {paper_gap:.1f})." if same else "."),
        f"- Shape only: scenario 1 {cmp('scenario1', 'shape')}, scenario 2 {cmp('scenario2', 'shape')}. "
        f"Visual only: scenario 1 {cmp('scenario1', 'visual')}, scenario 2 {cmp('scenario2', 'visual')}.",
    ]
    if not same:
        n = results["classes"]["class_set"]["classes"]
        lines.append(f"- These figures are for this run's {n} classes, not the paper's 20, so they are not "
                     f"compared with the paper's (chance is {100 / n:.1f}% here, 5.0% there).")
    lines += _missed_lines(results)
    if worst is not None and costs[worst] <= 0:
        lines.append(f"- No Kinect effect switched on alone costs accuracy here (the rig reaches "
                     f"{pct(results['effects']['baseline'])}% on the same scenes and light).")
    elif worst is not None:
        geometric = sum(v for k, v in costs.items() if k in GEOMETRY_EFFECTS)
        colour = sum(v for k, v in costs.items() if k not in GEOMETRY_EFFECTS)
        lines.append(f"- Switched on alone, the costliest Kinect effect is `{worst}` ({pct(costs[worst])} "
                     f"points off the rig's {pct(results['effects']['baseline'])}% on the same scenes and light); "
                     f"the geometric effects cost {pct(geometric)} points together, the colour effects "
                     f"{pct(colour)} (costs alone do not add up exactly: effects interact).")
    if h["best_fix_scenario2"] > h["best_fix_baseline"]:
        ci = h["best_fix_ci95"]
        where = ("chosen on half of the scenario-2 scenes and scored on the other half (where no fix scores "
                 f"{pct(h['best_fix_baseline'])}%)" if h["chosen_on"] == "validation scenes" else
                 "chosen on the same test scenes it is scored on, so the figure is optimistic")
        lines.append(f"- The best colour fix is `{h['best_fix']}`: scenario 2 at {pct(h['best_fix_scenario2'])}%, "
                     f"recovering {pct(h['best_fix_recovered'])}% [{pct(ci[0])}, {pct(ci[1])}] of the gap. It is "
                     f"{where}; the whole gap includes the change of scene, pose and lighting that no colour "
                     "fix can touch" + _sensor_share(results, h["best_fix"]) + ".")
    else:
        lines.append(f"- No colour fix beats no normalisation on scenario 2 here (the best, `{h['best_fix']}`, "
                     f"chosen on {h['chosen_on']}, reaches {pct(h['best_fix_scenario2'])}% against "
                     f"{pct(h['best_fix_baseline'])}% with no fix). That alone does not show a per-image "
                     "correction cannot undo the sensor's colour change: the whole gap also holds scene, pose "
                     "and lighting changes, and the image statistics include the background.")
    lines += _honesty(results)
    if not same:
        return lines
    why = ["- Why our figures differ from the paper's:"]
    if 100 * acc[("scenario1", "shape+visual")] < paper["scenario1"]["shape+visual"] - 3:
        why.append(f"scenario 1 trains on {n1} views in all, "
                   f"{'far ' if n1 < 1000 else ''}fewer than the paper's 4,800, and the network's test "
                   "split holds 15% of them, so its estimate is coarse;")
    why.append("scenario 2 is a simulated Kinect on simulated drops: its losses come from the modelled "
               "sensor effects and also from the change of scene, pose and lighting between the turntable "
               "and the dropped objects (the decomposition measures each; section 3 shares out the sensor "
               "part only), while the paper's real Kinect also saw other object instances, a real background "
               "and hand-placed poses;")
    if "stand-ins" in meta.get("meshes", ""):
        why.append("some or all objects are procedural stand-ins (simple primitives in flat colours), which "
                   "are easier to tell apart by shape and harder by colour than the real scans;")
    why.append("and our scenario-1 images are renders of the meshes, not the YCB photographs.")
    lines.append(" ".join(why))
    return lines


def _height_mm(key: str) -> str:
    from sim.facts import FACTS

    facts = FACTS.get(key)
    return "" if facts is None else f", {facts.dims_m[2] * 1000:.0f} mm high"


def _missed_lines(results: dict) -> list[str]:
    """What segmentation missed: classes never found, classes left out of training."""
    classes = results.get("classes", {})
    lines = []
    s1 = results["samples"]
    if s1.get("scenario1_missed"):
        lines.append(f"- Segmentation found nothing in {s1['scenario1_missed']} of {s1['scenario1']} "
                     "scenario-1 views" + (f" ({', '.join(f'`{k}`' for k in classes['never_found_scenario1'])} "
                                           "never)" if classes.get("never_found_scenario1") else "") + ".")
    untrained = results.get("untrained_classes") or []
    if untrained:
        named = ", ".join(f"`{k}`{_height_mm(k)}" for k in untrained)
        lines.append(f"- **Left out of both scenarios**: segmentation found {named} in fewer than 5 scenario-1 "
                     "views, too few to train on, so these classes are scored in neither scenario (both are "
                     "over the same classes; an object that stands no higher than the paper's 3 cm table "
                     "offset, or loses its depth on a dark surface, goes with the table).")
    return lines


def class_set_md(results: dict, meta: dict) -> list[str]:
    """The class-set note and the per-class table: views found per scenario, trained or not,
    where the mesh and the mass come from."""
    classes = results.get("classes")
    if not classes:
        return []
    cs = classes["class_set"]
    info = meta.get("classes", {})
    lines = [f"Classes: {cs['classes']}, {len(cs['in_paper'])} of them among the paper's 20"
             + (f", {len(cs['outside_paper'])} outside it ({', '.join(f'`{k}`' for k in cs['outside_paper'])})"
                if cs["outside_paper"] else "") + ".", ""]
    if not cs["is_paper_set"]:
        lines += ["> **The class set differs from the paper's 20 classes**: the paper's figures (Table I, "
                  "\"paper\" rows) are for its classes and are shown for reference only, not as a target.", ""]
    lines += ["| class | paper's 20 | mesh | mass | S1 found / views | S2 found / views | trained |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for key, c in classes["per_class"].items():
        i = info.get(key, {})
        mass = "" if "mass_kg" not in i else \
            f"{1000 * i['mass_kg']:.0f} g" + (" (estimated)" if i["mass_estimated"] else "")
        lines.append(f"| {key} | {'yes' if key in cs['in_paper'] else 'no'} | {i.get('mesh', '')} | {mass} | "
                     f"{c['scenario1_found']} / {c['scenario1_views']} | {c['scenario2_found']} / "
                     f"{c['scenario2_views']} | {'yes' if c['trained'] else 'no'} |")
    return lines + [""]


PART_MEANING = {
    "protocol": "the paper's 70/15/15 split of near-duplicate turntable views against held-out turntable arcs",
    "scene": "the turntable against the lab table (the rig, studio light, objects upright, tripod views)",
    "pose": "objects standing upright against dropped (the rig, studio light, the same placements)",
    "lighting": "the studio light against the lab's (the rig, the same drops)",
    "sensor": "the rig against the Kinect (the very same drops, views and light)",
}


def decomposition_md(results: dict, figures: dict) -> list[str]:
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


def _gain(log_value: float) -> str:
    return f"x{math.exp(log_value):.2f}"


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
             f"under the {place['target_lighting']} light. Each patch's pixels come from the render (where the "
             f"pixel's ray meets the chart's plane at the rendered depth), eroded by {place['patch_margin_px']} px "
             f"and averaged in linear RGB; patches with fewer than {place['min_patch_px']} px in either view are "
             "left out of the fit.", "",
             "| sensor / seed | chart centre (m) | camera distance (m) | patches used | "
             "pixels per patch (min-max; rig) | shift to the rig: brightness, R G B chroma "
             "| 3x3 fit residual after the chains |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, f in cal["frames"].items():
        px, rig = f["patch_pixels"], f["rig_patch_pixels"]
        sh = f["shift"]
        centre = ", ".join(f"{v:.3f}" for v in f["chart_centre_m"])
        lines.append(f"| {name} | {centre} | {f['camera_distance_m']:.2f} | {f['patches_used']} of 24 | "
                     f"{min(px)}-{max(px)}; {min(rig)}-{max(rig)} | "
                     f"{_gain(sh['brightness'])}, {' '.join(_gain(v) for v in sh['chroma'])} | "
                     f"{pct(f['fit_residual_after_chain'])}% |")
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


def _sensor_share(results: dict, fix: str) -> str:
    """", and it recovers x% [lo, hi] of the sensor part alone" when the decomposition ran."""
    r = results["fixes"].get(fix, {}).get("sensor_recovered")
    if not r or r["share"] != r["share"]:
        return ""
    return (f"; against the sensor part alone (the rig against the Kinect on the same scenes and light) it "
            f"recovers {pct(r['share'])}% [{pct(r['ci95'][0])}, {pct(r['ci95'][1])}] (on every scenario-2 scene)")


def _honesty(results: dict) -> list[str]:
    """Lines on what the run can detect and on classifiers left at chance."""
    lines = []
    det = results.get("detectable", {})
    if det and det.get("fixes") == det.get("fixes"):
        lines.append(f"- What this run can detect: a paired change in scenario-2 accuracy of about "
                     f"{pct(det['fixes'])} points (a fix against none, on the same scenes) or "
                     f"{pct(det['effects'])} points (an effect's cost) is found with 80% power at the 5% level "
                     "(from the scene-bootstrap intervals, median over the comparisons); smaller ones can "
                     "pass unseen, so a fix or an effect within that margin of zero is not shown to do nothing.")
    flagged = results.get("at_chance", [])
    if flagged:
        cells = ", ".join(f"{f['classifier']} {f['features']} {f['scenario']} ({f['sensor']}: "
                          f"{pct(f['accuracy'])}%{', collapsed training' if f['collapsed_runs'] else ''})"
                          for f in flagged)
        factor, chance = flagged[0]["factor"], flagged[0]["chance"]
        lines.append(f"- **At chance** (at most {factor:.1f} x chance, {pct(chance)}%, or a network "
                     f"training that stayed collapsed after its restarts): {cells}. Read these cells as "
                     "failures, not as measurements of the gap.")
    return lines


def write_report(results: dict, figures: dict[str, str], config: dict, meta: dict) -> str:
    """The text of report.md."""
    h = headline(results)
    lines = ["# ycbgap study: the YCB-to-Kinect gap", ""]
    if config.get("quick"):
        lines += ["> **Quick run**: every section at reduced size (fewer views and seeds: "
                  f"{config['s1_orientations']} turntable orientations per camera, {config['s2_views']} "
                  f"Kinect views per object, {config['seeds']} seed(s)). Use the full study for figures to cite.", ""]
    lines += [f"Meshes: {meta['meshes']}. Seed {config['seed']}. Main sensor `{results['main_sensor']}`, "
              f"main classifier `{results['main_classifier']}`.", "",
              *class_set_md(results, meta),
              "## Headline", "",
              f"| scenario 1 | scenario 2 | gap | best fix (chosen on {h['chosen_on']}) | its scenario 2"
              f"{' (test scenes)' if h['chosen_on'] == 'validation scenes' else ''} | gap recovered |",
              "| --- | --- | --- | --- | --- | --- |",
              f"| {pct(h['scenario1'])} | {pct(h['scenario2'])} | {pct(h['gap'])} | {h['best_fix']} | "
              f"{pct(h['best_fix_scenario2'])} | {pct(h['best_fix_recovered'])} |", "",
              *decomposition_md(results, figures),
              "## Reading", "", *reading(results, h, meta), "",
              "## 1. Table I (accuracy %, 95% cluster-bootstrap interval: scenario 1 resamples objects, "
              "scenario 2 scenes)", ""]
    for sensor in results["table1"]:
        lines += [f"Scenario 2 sensor: `{sensor}`", "", *table_one_md(results, sensor), ""]
    lines += [f"![Table I]({figures['table1']})", "", "## 2. Confusion matrices", "",
              f"![scenario 1]({figures['confusion_s1']}) ![scenario 2]({figures['confusion_s2']})", "",
              "## 3. Where the sensor part comes from", "",
              f"On the Kinect's own scenes and light (every seed's scenario-2 drops under the lab's "
              f"light, each seen by that seed's network): the rig reaches {pct(results['effects']['baseline'])}%"
              + (f", the Kinect {pct(results['effects']['kinect'])}%" if "kinect" in results["effects"] else "")
              + ". Each effect is switched on alone over the rig, and off alone from the Kinect "
              "(leave one out: the points the Kinect gains without it).", "",
              "| effect | accuracy alone | cost alone (points, scene interval) | shape-only cost | visual-only cost "
              "| leave one out (points, scene interval) |",
              "| --- | --- | --- | --- | --- | --- |"]
    acc = results["effects"]["accuracy"]
    loo, loo_ci = results["effects"].get("leave_one_out", {}), results["effects"].get("leave_one_out_interval", {})
    for e in results["effects"]["cost_alone"]:
        split = [acc["none"][fs]["accuracy"] - acc[f"alone/{e}"][fs]["accuracy"] for fs in ("shape", "visual")]
        ci = results["effects"].get("cost_interval", {}).get(e, {}).get("ci95", [float("nan")] * 2)
        lci = loo_ci.get(e, {}).get("ci95", [float("nan")] * 2)
        lines.append(f"| {e} | {cell(acc[f'alone/{e}']['shape+visual'])} | "
                     f"{pct(results['effects']['cost_alone'][e])} [{pct(ci[0])}, {pct(ci[1])}] | "
                     f"{pct(split[0])} | {pct(split[1])} | {pct(loo.get(e))} [{pct(lci[0])}, {pct(lci[1])}] |")
    lines += shapley_md(results.get("shapley"))
    if "shapley" in figures:
        lines += ["", f"![shapley]({figures['shapley']})"]
    lines += ["", f"![waterfall]({figures['waterfall']})", "", "## 4. Colour fixes", "",
              "| fix | scenario 1 | scenario 2 | change against none (points, paired scene interval) "
              "| gap recovered (%) | sensor part recovered (%) |", "| --- | --- | --- | --- | --- | --- |"]
    for fix, row in results["fixes"].items():
        g = row["gap_recovered"]
        c = row.get("change", {"difference": float("nan"), "ci95": [float("nan")] * 2})
        sr = row.get("sensor_recovered", {"share": float("nan"), "ci95": [float("nan")] * 2})
        lines.append(f"| {fix} | {cell(row['scenario1'])} | {cell(row['scenario2'])} | "
                     f"{pct(c['difference'])} [{pct(c['ci95'][0])}, {pct(c['ci95'][1])}] | "
                     f"{pct(g['share'])} [{pct(g['ci95'][0])}, {pct(g['ci95'][1])}] | "
                     f"{pct(sr['share'])} [{pct(sr['ci95'][0])}, {pct(sr['ci95'][1])}] |")
    lines += calibration_md(results, figures)
    lines += ["", f"![fixes]({figures['fixes']})", "", "## 5. Segmentation on multi-object scenes", "",
              "| sensor | frames | objects | mean IoU | merged | split | missed | spurious |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for sensor, s in results["segmentation"].items():
        lines.append(f"| {sensor} | {s['frames']} | {s['objects']} | {s['mean_iou']:.3f} | {s['merged']} | "
                     f"{s['split']} | {s['missed']} | {s['spurious']} |")
    lines += ["", "## Sample frames", "", f"![sensors]({figures['sensors']})", "",
              "## Configuration and versions", "", "```json",
              json.dumps({"config": config, "versions": meta["versions"]}, indent=2, sort_keys=True), "```", ""]
    return "\n".join(lines)
