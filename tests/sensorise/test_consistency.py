"""``ycbgap sensorise --check-native``: an ideal render sensorised against the same scene
rendered through the sensor natively (stand-in meshes, one scene, two views)."""

from __future__ import annotations

import json

import imageio.v3 as iio
import pytest

from benchmarks.cli import main
from benchmarks.realism.frames import real_frames
from benchmarks.sensorise.consistency import CONTROL, SETS, ideal_profile, signature_table
from render.sensors import get_sensor

#: The depth signatures the sensorised frames reproduce: the disparity quantisation, the
#: axial noise, the dropouts as a whole and the projector shadow's side.
DEPTH_AGREE = ("C", "gap_2.0_2.25_mm", "gap_3.0_3.5_mm", "sd9_2.0_mm", "sd9_2.5_mm",
               "sd9_3.0_mm", "missing", "missing_edge", "missing_else", "hole_shadow_side",
               "beyond_4m")
#: The colour signatures within the rule: the cast, the colourfulness and the sensor noise.
COLOUR_AGREE = ("r_over_g", "b_over_g", "cast", "chroma", "saturation", "noise_r", "noise_g",
                "noise_b")


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    out = tmp_path_factory.mktemp("check") / "out"
    with pytest.MonkeyPatch.context() as patch:  # the stand-in meshes, whatever the environment
        patch.delenv("YCBGAP_YCB_ROOT", raising=False)
        code = main(["sensorise", "--check-native", "--sensor", "kinect_v1", "--scenes", "1",
                     "--views", "2", "--control", "--out", str(out), "--no-progress"])
    assert code == 0
    return out, json.loads((out / "consistency.json").read_text())


def test_the_ideal_profile_switches_off_every_depth_and_colour_stage_and_the_registration_error():
    sensor = ideal_profile("xtion").sensor()
    names = sensor.stage_names()
    assert not any(sensor.enabled(n) for n in names["depth_stages"] + names["colour_stages"])
    assert not sensor.enabled("registration_error")
    assert sensor.enabled("native_resolution") == get_sensor("xtion").enabled("native_resolution")


@pytest.mark.slow
def test_sensorised_signatures_lie_in_the_native_range(checked):
    out, doc = checked
    assert {k: v for k, v in doc["frames"].items()} == dict.fromkeys(SETS, 2)
    table = doc["signatures"]
    outside = {k: table[k]["verdict"] for k in DEPTH_AGREE + COLOUR_AGREE
               if table[k]["verdict"] != "ok"}
    assert not outside
    for key, row in table.items():
        assert (row["why"] is None) == (row["verdict"] == "ok" or row["range"] is None), key


@pytest.mark.slow
def test_the_check_fails_when_the_sensorised_side_is_the_ideal_frames(checked):
    out, _ = checked
    frames = {name: real_frames(out / name, limit=2) for name in SETS}
    table = signature_table(frames["native"], frames["ideal"], frames["ideal"])
    failing = {k for k in DEPTH_AGREE + COLOUR_AGREE if table[k]["verdict"] != "ok"}
    assert {"C", "sd9_2.5_mm", "hole_shadow_side", "noise_g", "cast"} <= failing


@pytest.mark.slow
def test_the_control_renders_the_same_cameras_with_other_noise(checked):
    out, doc = checked
    scene = "test/000000"
    assert (out / CONTROL / scene / "scene_gt.json").read_text() == \
        (out / "native" / scene / "scene_gt.json").read_text()
    depth = [iio.imread(out / name / scene / "depth" / "000000.png") for name in ("native", CONTROL)]
    assert (depth[0] != depth[1]).mean() > 0.1
    assert set(doc["control"]["signatures"]) == set(doc["signatures"])


@pytest.mark.parametrize(("extra", "expected"), [
    (["--in", "somewhere", "--sensor", "kinect_v1"], "--check-native renders its own scenes"),
    (["--sensor", "kinect_v9"], "kinect_v9"),
    ([], "give --sensor"),
    (["--sensor", "kinect_v1", "--models", "no_such_models"], "no_such_models"),
    (["--sensor", "kinect_v1"], "holds native/ of an earlier check"),
])
def test_bad_check_native_options_are_one_line_errors_and_write_nothing(tmp_path, capsys, extra,
                                                                         expected):
    out = tmp_path / "out"
    earlier = "earlier check" in expected
    if earlier:
        (out / "native").mkdir(parents=True)
    code = main(["sensorise", "--check-native", "--out", str(out), *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("ycbgap sensorise: error:") and expected in err and "\n" not in err
    assert sorted(p.name for p in out.iterdir()) == ["native"] if earlier else not out.exists()
