"""The colour fixes scored against what they aim at: Holm's adjustment, paired comparisons
with the best fix, test-scene figures that ignore the validation scenes, and the lab-light
calibration target."""

import numpy as np
import pytest

from benchmarks.study import keys
from benchmarks.study.calibration import CCM_TARGETS, Calibration
from benchmarks.study.config import quick
from benchmarks.study.evaluate import Outcome
from benchmarks.study.fitting import fit_fixes
from benchmarks.study.sections.colour_fixes import fix_selection, part_recovery, selection_md
from benchmarks.study.stats import holm, paired_comparisons
from render.colour.srgb import srgb_encode

SCENES, VIEWS = 60, 4
SCENE = np.repeat(np.arange(SCENES), VIEWS)
TRUTH = [("a", "b", "c")[s % 3] for s in SCENE]


def outcome(correct) -> Outcome:
    correct = np.asarray(correct, bool)
    pred = [t if c else "x" for t, c in zip(TRUTH, correct, strict=True)]
    return Outcome([float(correct.mean())], list(TRUTH), pred, [str(s) for s in SCENE])


def planted(rate: float, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).random(len(SCENE)) < rate


def test_holm_adjusts_a_hand_computed_case():
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1: 0.02, 0.03, 0.06, 0.04 -> running max 0.06
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_allclose(holm([0.5, 0.6]), [1.0, 1.0])  # capped at 1
    out = holm([np.nan, 0.02, 0.04])  # a missing p counts for nothing: m = 2
    assert np.isnan(out[0]) and out[1:] == pytest.approx([0.04, 0.04])
    with pytest.raises(ValueError, match=r"p_values must be \(m,\)"):
        holm(np.zeros((2, 2)))


def test_a_fix_planted_better_is_resolved_and_two_equal_fixes_are_not():
    good = planted(0.9, 1)
    values = np.c_[good, planted(0.3, 2), good, planted(0.9, 3)].astype(float)  # best, worse, twin, alike
    c = paired_comparisons(values, SCENE, 0, rng=np.random.default_rng(0), resamples=2000)
    assert c.resolved.tolist() == [False, True, False, False]
    assert c.difference[1] == pytest.approx(values[:, 1].mean() - values[:, 0].mean())
    assert c.p[2] == 1.0 and c.high[1] < 0 < c.high[3] and c.low[3] < 0
    assert np.isnan(c.p[0]) and c.p_holm[1] == pytest.approx(min(1.0, 3 * c.p[1]))


def test_the_selection_compares_every_fix_with_the_best_on_the_test_scenes():
    good = planted(0.9, 1)
    rows = {"none": {"o2": outcome(planted(0.2, 4))}, "good": {"o2": outcome(good)},
            "twin": {"o2": outcome(good)}, "worse": {"o2": outcome(planted(0.3, 2))}}
    sel = fix_selection(rows, 1.0, np.random.default_rng(0), 2000, np.random.default_rng(1))
    comp = sel["comparisons"]
    assert sel["best"] == "good" and comp["against"] == "good" and comp["comparisons"] == 3
    assert comp["resolved"] == ["none", "worse"] and comp["not_resolved"] == ["twin"]
    assert sel["split"] == f"{sel['validation_scenes']} validation / {sel['test_scenes']} test scenes"
    assert sel["validation_scenes"] + sel["test_scenes"] == SCENES
    text = "\n".join(selection_md(sel))
    assert "| worse |" in text and "of `none`, `worse`;" in text and sel["split"] in text


def test_too_few_resamples_for_holm_are_said_to_resolve_nothing():
    rows = {"none": {"o2": outcome(planted(0.2, 4))}, "good": {"o2": outcome(planted(0.9, 1))},
            "worse": {"o2": outcome(planted(0.3, 2))}}
    sel = fix_selection(rows, 1.0, np.random.default_rng(0), 20, np.random.default_rng(1))
    assert sel["comparisons"]["resolved"] == []  # the smallest p, 2/21, times 2 is above 0.05
    text = "\n".join(selection_md(sel))
    assert "resolves none of the 2 differences" in text and "no difference can be resolved at this size" in text


def _selection(rows, rigs):
    return fix_selection(rows, 0.95, np.random.default_rng(5), 300, np.random.default_rng(1), rigs,
                         np.random.default_rng(6))


def test_no_figure_of_the_best_fix_moves_with_the_validation_scenes():
    rows = {"none": {"o2": outcome(planted(0.2, 4))}, "good": {"o2": outcome(planted(0.7, 1))},
            "other": {"o2": outcome(planted(0.5, 2))}}
    rigs = {"rig_lab": outcome(planted(0.8, 7)), "rig_studio": outcome(planted(0.9, 8))}
    first = _selection(rows, rigs)
    validation = np.isin(SCENE.astype(str), first["validation_scene_ids"])
    changed = {}
    for name, flip in (("none", 0), ("good", 1), ("other", 0)):  # the best still wins on validation
        correct = rows[name]["o2"].correct().astype(bool)
        correct[validation] = bool(flip)
        changed[name] = {"o2": outcome(correct)}
    again = _selection(changed, rigs)
    assert again["best"] == first["best"] == "good" and again["validation_accuracy"] == 1.0
    for key in ("test_accuracy", "test_accuracy_ci95", "test_accuracy_none", "test_recovered",
                "test_sensor_recovered", "test_lighting_sensor_recovered", "comparisons", "split"):
        assert again[key] == first[key], key
    assert first["test_sensor_recovered"]["against"].startswith("the sensor part")


def test_a_share_of_a_part_is_measured_against_its_rig():
    scene = np.repeat(np.arange(40), 5)
    right = np.arange(len(scene)) % 5  # 0-4 in every scene
    base, fixed, rig = (Outcome([0.0], ["a"] * len(scene), ["a" if r < k else "x" for r in right],
                                [str(s) for s in scene]) for k in (1, 2, 3))  # 20%, 40%, 60% right
    r = part_recovery(base, fixed, rig, np.random.default_rng(0), 200)
    assert r["share"] == pytest.approx(0.5) and r["part"] == pytest.approx(0.4)
    assert r["ci95"] == pytest.approx([0.5, 0.5])  # every scene the same: nothing to vary
    half = part_recovery(base, fixed, rig, np.random.default_rng(0), 200, keep=scene < 20)
    assert half["share"] == pytest.approx(0.5)


def test_a_calibration_is_fitted_onto_the_rig_under_each_target_light():
    rng = np.random.default_rng(3)
    kinect = rng.uniform(0.05, 0.4, (24, 3))
    lab = kinect * [1.2, 1.0, 0.8]  # the sensor alone: per-channel gains
    studio = lab * 2.0  # and the lighting: a brighter light
    view = {"pixels": np.full(24, 100)}
    calibration = Calibration({("kinect_v1", 0): ({**view, "linear": kinect}, {**view, "linear": studio})},
                              {(0, "lab"): {**view, "linear": lab}, (0, "studio"): {**view, "linear": studio}})
    config = quick(fixes=("none", "ccm_cheung"), s2_sensors=("kinect_v1",))
    fixes = fit_fixes(config, calibration)
    columns = ("none", "ccm_cheung@kinect_v1/0/lab", "ccm_cheung@kinect_v1/0/studio")
    assert keys.test_fixes(config, "kinect_v1") == columns
    assert CCM_TARGETS == ("lab", "studio")
    colours = srgb_encode(kinect).astype(float) * 255
    for light, target in (("lab", lab), ("studio", studio)):
        mapped = fixes[f"ccm_cheung@kinect_v1/0/{light}"].transform_colours(colours)
        np.testing.assert_allclose(mapped, srgb_encode(target).astype(float) * 255, atol=0.5)
    with pytest.raises(ValueError, match="no view of the rig under the 'dim' light"):
        calibration.target("kinect_v1", 0, "dim")
