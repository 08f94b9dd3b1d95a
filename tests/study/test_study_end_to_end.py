"""A tiny configuration of the whole study, end to end (renders, features, report)."""

import json
import re

import pytest

from benchmarks.cli import main
from benchmarks.study.headline import headline
from benchmarks.study.markdown import pct
from benchmarks.study.report import reading

pytestmark = pytest.mark.slow

TINY = {"objects": ["003_cracker_box", "056_tennis_ball", "006_mustard_bottle"], "s1_orientations": 3,
        "s2_views": 2, "effect_views": 1, "effect_objects": 3, "effects": ["depth_noise", "illuminant_spectrum"],
        "fixes": ["none", "grey_world", "ccm_cheung", "augmentation"], "s2_sensors": ["kinect_v1"],
        "classifiers": ["network", "knn_fine"], "multi_scenes": 1, "multi_objects": 3,
        "seeds": 1, "bootstrap": 50, "workers": 1, "leave_one_out": True}


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    config = folder / "tiny.json"
    config.write_text(json.dumps(TINY))
    out = folder / "out"
    assert main(["study", "--quick", "--config", str(config), "--out", str(out)]) == 0
    return config, out


def test_report_has_every_section_and_the_figures(tiny_study):
    _, out = tiny_study
    report = (out / "report.md").read_text()
    for heading in ("Quick run", "## The gap taken apart", "## 1. Table I", "## 2. Confusion",
                    "## 3. Where the sensor part", "## 4. Colour fixes", "## 5. Segmentation", "## Reading",
                    "Configuration and versions"):
        assert heading in report
    assert "**The chart is in the scene.**" in report and "Augmentation (`augmentation` row) spans" in report
    assert "inside the span" in report and "Mallett and Yuksel 2019" in report
    for name in ("table1.png", "confusion_scenario1.png", "confusion_scenario2.png",
                 "gap_waterfall.png", "fixes.png", "sensors.png", "decomposition.png", "shapley.png",
                 "calibration.png"):
        assert (out / name).stat().st_size > 1000
        assert name in report


def test_report_and_results_agree(tiny_study):
    _, out = tiny_study
    results = json.loads((out / "results.json").read_text())
    report = (out / "report.md").read_text()
    table = results["results"]["table1"]["kinect_v1"]
    for name, row in table.items():
        line = next(ln for ln in report.splitlines() if ln.startswith(f"| {name} |"))
        cells = [c.strip() for c in line.strip("|").split("|")][1:]
        expected = [row[fs][sc] for sc in ("scenario1", "scenario2")
                    for fs in ("shape", "visual", "shape+visual")]
        for text, summary in zip(cells, expected, strict=True):
            assert text.startswith(pct(summary["accuracy"]) + " [")
    assert results["config"]["objects"] == TINY["objects"]
    assert results["versions"]["ycbgap"] != "missing"
    assert re.search(r"\| 36\.|\d+\.\d \|", report)
    dec = results["results"]["decomposition"]
    assert sum(p["difference"] for p in dec["parts"].values()) == pytest.approx(dec["gap"])
    row = results["results"]["table1"]["kinect_v1"]["network"]["shape+visual"]
    assert dec["gap"] == pytest.approx(row["scenario1"]["accuracy"] - row["scenario2"]["accuracy"], abs=1e-9)
    fixes = results["results"]["fixes"]
    assert {"sensor_recovered", "lighting_sensor_recovered"} <= set(fixes["grey_world"])
    assert fixes["ccm_cheung@lab"]["target"] == {"sensor": "ycb_rig", "lighting": "lab"}
    assert fixes["ccm_cheung@studio"]["target"]["lighting"] == "studio" and "ccm_cheung" not in fixes
    cal = results["results"]["calibration"]
    frame = cal["frames"]["kinect_v1/0"]
    assert frame["patches_used"] == 24 and min(frame["patch_pixels"]) >= cal["placement"]["min_patch_px"]
    assert set(frame["fits"]) == {"lab", "studio"} and len(frame["fits"]["lab"]["ccm_cheung"]) == 3
    assert frame["fits"]["lab"] != frame["fits"]["studio"]  # two targets, two matrices
    assert frame["targets"]["lab"]["patches_used"] == 24
    assert cal["augmentation_span"]["brightness_sigma"] * cal["augmentation_span"]["z95"] >= \
        abs(frame["shift"]["brightness"])
    assert cal["spectral_linearity"]["kinect_v1"]["in_scene"] < 1e-5
    assert "calibration_s" in results["timings"]
    sections = results["timings"]["sections_cpu_s"]  # a fresh cache: every section did work
    assert {"scenario1", "scenario2", "effects", "decomposition", "multi"} <= set(sections)
    assert all(v > 0 for v in sections.values())
    selection = results["results"]["fix_selection"]
    if selection is not None:
        assert selection["split_seed"] == [0, 11]
        assert selection["split"] in report and "Holm-adjusted p" in report
        assert set(selection["comparisons"]["rows"]) == set(fixes) - {selection["best"]}
    assert results["seeds"]["fix_selection_split"] == [0, 11]


def test_same_seed_gives_identical_numbers(tiny_study, tmp_path, monkeypatch):
    config, out = tiny_study
    monkeypatch.setenv("YCBGAP_CACHE_DIR", str(tmp_path / "fresh-cache"))  # recompute everything
    again = tmp_path / "again"
    assert main(["study", "--quick", "--config", str(config), "--out", str(again)]) == 0
    first = json.loads((out / "results.json").read_text())["results"]
    second = json.loads((again / "results.json").read_text())["results"]
    assert first == second


def test_a_second_run_recomputes_only_what_changed(tiny_study, tmp_path):
    import os
    from pathlib import Path

    cache = Path(os.environ["YCBGAP_CACHE_DIR"]) / "study"
    before = set(cache.glob("*.npz"))
    _, out = tiny_study
    first = json.loads((out / "results.json").read_text())["results"]
    changed = dict(TINY, effects=TINY["effects"] + ["compression"])
    config = tmp_path / "changed.json"
    config.write_text(json.dumps(changed))
    assert main(["study", "--quick", "--config", str(config), "--out", str(tmp_path / "out")]) == 0
    new = set(cache.glob("*.npz")) - before
    # Only the four new effect settings (compression alone, all three, and the two leave-one-out
    # settings that keep compression; the Shapley settings are among these), 3 objects each.
    assert len(new) == 4 * len(TINY["objects"])
    second = json.loads((tmp_path / "out" / "results.json").read_text())["results"]
    assert second["table1"] == first["table1"]


def test_the_study_saves_a_model_that_recognize_can_use(tiny_study, tmp_path):
    import numpy as np

    from recognition import load_model

    _, out = tiny_study
    model = load_model(out / "model")
    assert sorted(model.classifier.classes_) == sorted(TINY["objects"])
    assert model.classifier.predict(np.zeros((1, 15))).shape == (1,)


def test_the_reading_of_a_study_without_fixes_names_no_best_fix(tiny_study):
    _, out = tiny_study
    results = json.loads((out / "results.json").read_text())["results"]
    h = dict(headline(results), best_fix="none")
    lines = reading(results, h)
    assert any("No colour fix was configured" in line for line in lines)
    assert not any("best colour fix" in line or "No colour fix beats" in line for line in lines)
