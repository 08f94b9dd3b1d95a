"""``report.md``: the run, its classes and the headline, every section's part
(:mod:`benchmarks.study.sections`), a reading of the results, the configuration."""

from __future__ import annotations

import json

from sim.facts import FACTS

from .config import FEATURE_SETS
from .effects import GEOMETRY_EFFECTS
from .headline import headline, paper_set
from .markdown import pct
from .sections import SECTIONS
from .sections.colour_fixes import sensor_share

#: The reading of the results stands after the sections of a lower ``report_rank`` (the
#: decomposition) and before the others.
READING_RANK = 15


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
    if h["best_fix"] == "none":
        lines.append("- No colour fix was configured (`fixes` holds only `none`), so none is compared.")
    elif h["best_fix_scenario2"] > h["best_fix_baseline"]:
        ci = h["best_fix_ci95"]
        selection = results.get("fix_selection") or {}
        where = (f"chosen on validation scenes and scored on test scenes only ({selection.get('split')}; "
                 f"{pct(h['best_fix_baseline'])}% there without a fix)" if h["chosen_on"] == "validation scenes" else
                 "chosen on the same test scenes it is scored on, so the figure is optimistic")
        on = " on the test scenes" if h["chosen_on"] == "validation scenes" else ""
        lines.append(f"- The best colour fix is `{h['best_fix']}`: scenario 2 at {pct(h['best_fix_scenario2'])}%{on}, "
                     f"recovering {pct(h['best_fix_recovered'])}% [{pct(ci[0])}, {pct(ci[1])}] of the gap. It is "
                     f"{where}; the whole gap includes the change of scene, pose and lighting that no colour "
                     "fix can touch" + sensor_share(results.get("fix_selection")) + ".")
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
    """The text of report.md: the run, its classes and the headline; then each section of
    :data:`benchmarks.study.sections.SECTIONS` by ``report_rank``, the reading of the results
    among them at :data:`READING_RANK`; the sample frames and the configuration last."""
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
              f"{pct(h['best_fix_scenario2'])} | {pct(h['best_fix_recovered'])} |", ""]
    ranked = sorted(SECTIONS, key=lambda section: section.report_rank)
    for section in (s for s in ranked if s.report_rank < READING_RANK):
        lines += section.markdown(results, figures)
    lines += ["## Reading", "", *reading(results, h, meta), ""]
    for section in (s for s in ranked if s.report_rank >= READING_RANK):
        lines += section.markdown(results, figures)
    lines += ["", "## Sample frames", "", f"![sensors]({figures['sensors']})", "",
              "## Configuration and versions", "", "```json",
              json.dumps({"config": config, "versions": meta["versions"]}, indent=2, sort_keys=True), "```", ""]
    return "\n".join(lines)
