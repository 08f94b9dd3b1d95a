"""The study's Shapley glue: settings, jobs and the section from phase results."""

import numpy as np
import pytest

from benchmarks.study.config import quick
from benchmarks.study.effects import hybrid_sensor
from benchmarks.study.evaluate import Samples
from benchmarks.study.keys import Phase
from benchmarks.study.sections import attribution


def test_seven_groups_give_128_settings_of_the_effects_scenes():
    config = quick(effect_objects=2, attribution="shapley")
    jobs = attribution.jobs(config)
    assert len(jobs) == 128 and all(len(j) == 2 for j in jobs.values())
    assert jobs[Phase("shapley", "none")][0].sensor == hybrid_sensor(())
    everything = "+".join(attribution.GROUPS)
    assert jobs[Phase("shapley", everything)][0].sensor == hybrid_sensor(config.effects)
    assert jobs[Phase("shapley", everything)][0].lighting == "lab"
    with pytest.raises(ValueError, match="does not switch"):
        attribution.jobs(quick(effects=("depth_noise",)), groups=attribution.GROUPS)


def test_the_quick_plan_has_16_settings_and_none_plans_nothing():
    jobs = attribution.jobs(quick(effect_objects=2))
    assert len(jobs) == 16 and all(j[0].lighting == "lab" for j in jobs.values())
    assert attribution.jobs(quick(attribution="none")) == {}
    # Groups follow the config's effects: two depth effects alone leave one group, no game.
    assert attribution.groups_for(quick(effects=("depth_noise", "resolution"))) is None
    three = attribution.groups_for(quick(effects=("exposure", "white_balance", "tone_curve")))
    assert set(three) == {"exposure", "white_balance", "colour_noise"}


def test_the_study_plan_runs_a_shared_setting_once():
    from benchmarks.study.planning import plan
    from benchmarks.study.pool import _distinct

    p = plan(quick(objects=["013_apple", "024_bowl"], effects=("exposure", "white_balance"), fixes=("none",),
                   s2_sensors=("kinect_v1",), multi_scenes=0))
    assert set(p.jobs) >= {Phase("shapley", "none"), Phase("shapley", "exposure+white_balance"),
                           Phase("effects", "none"), Phase("effects", "all")}
    order = [(ph, i, j) for ph, js in p.jobs.items() for i, j in enumerate(js)]
    distinct, copies = _distinct(order)
    assert copies[(Phase("shapley", "none"), 0)] == (Phase("effects", "none"), 0)
    assert copies[(Phase("shapley", "exposure"), 1)] == (Phase("effects", "alone/exposure"), 1)
    assert len(distinct) + len(copies) == len(order)


@pytest.fixture()
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("YCBGAP_CACHE_DIR", str(tmp_path / "cache"))


def _phase(rng, noise, n_scenes=12, views=3):
    """Job results of one setting: three classes, features blurred by ``noise``."""
    out = []
    for j in range(n_scenes):
        label = "abc"[j % 3]
        centre = {"a": 0.0, "b": 2.0, "c": 4.0}[label]
        visual = centre + rng.normal(0, noise, (views, 1, 12))
        out.append({"ok": np.ones(views, bool), "shape": centre + rng.normal(0, noise, (views, 3)),
                    "visual": visual, "label": np.array([label] * views)})
    return out


def test_the_section_shares_out_the_whole_cost(_cache):
    rng = np.random.default_rng(0)
    groups = {"blur": ("depth_noise",), "more_blur": ("illuminant_spectrum",)}
    noise = {"none": 0.3, "blur": 1.5, "more_blur": 1.0, "blur+more_blur": 3.0}
    results = {Phase("shapley", k): _phase(np.random.default_rng(i), v) for i, (k, v) in enumerate(noise.items())}
    X = np.repeat(np.array([0.0, 2.0, 4.0]), 10)[:, None] * np.ones(15) + rng.normal(0, 0.3, (30, 15))
    train = Samples(X, np.repeat(np.array(["a", "b", "c"]), 10), np.ones(30, bool))
    out = attribution.section(quick(bootstrap=100, effect_objects=12), results, train, "knn_fine", rng,
                              groups=groups)
    rows = out["players"]
    assert out["method"] == "exact" and out["evaluations"] == 4
    assert sum(r["shapley"] for r in rows.values()) == pytest.approx(out["total"])
    assert rows["blur"]["shapley"] > 0 and out["total"] > 0  # blurring costs accuracy
    assert attribution.section(quick(), {}, train, "knn_fine", rng) is None


def test_leave_one_out_settings_follow_the_config():
    from benchmarks.study.keys import effect_settings

    full_set = effect_settings(quick(effects=("exposure", "depth_noise"), leave_one_out=True))
    assert full_set["without/exposure"] == ("depth_noise",) and full_set["all"] == ("exposure", "depth_noise")
    assert not any(k.startswith("without/") for k in effect_settings(quick(effects=("exposure", "depth_noise"))))


@pytest.mark.parametrize("preset", sorted(attribution.PRESETS))
def test_a_group_that_swaps_the_colour_cameras_intrinsics_says_so_in_its_name(preset):
    from render.sensors import get_sensor

    rig = get_sensor("ycb_rig")
    for name, effects in attribution.PRESETS[preset].items():
        swaps = hybrid_sensor(effects).rgb_intrinsics != rig.rgb_intrinsics
        assert swaps == ("resolution" in name), (name, effects)
