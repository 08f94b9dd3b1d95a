"""The study at scale: its scene bundles as Ray tasks give the results of a local run, and a
sweep renders the turntable once for every value that leaves its pixels alone."""

import json
import sys

import pytest

from benchmarks.cli import main

# pipeline (and the calibration it loads) bound frames.cameras_for as they loaded: the count
# below sees the renders of jobs' views, not the sample frames or the calibration frames.
from benchmarks.study import frames, pipeline  # noqa: F401

#: The smallest study that still fits fixes and trains: two objects, six turntable views each.
SMALL = {"objects": ["003_cracker_box", "056_tennis_ball"], "s1_orientations": 3, "s2_views": 1,
         "effect_views": 1, "effect_objects": 2, "effects": ["exposure"],
         "fixes": ["none", "grey_world", "ccm_cheung", "augmentation"], "s2_sensors": ["kinect_v1"],
         "classifiers": ["knn_fine"], "multi_scenes": 0, "seeds": 1, "bootstrap": 10, "workers": 1,
         "decomposition": False, "attribution": "none"}
#: What two runs of the same study may differ in: how long they took.
TIMINGS = ("elapsed_s", "timings")


def _results(out):
    document = json.loads((out / "results.json").read_text())
    return {k: v for k, v in document.items() if k not in TIMINGS}


@pytest.mark.slow
def test_a_study_on_a_local_ray_instance_gives_the_results_of_a_local_run(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    config = tmp_path / "small.json"
    config.write_text(json.dumps(SMALL))
    monkeypatch.setenv("YCBGAP_CACHE_DIR", str(tmp_path / "cache-local"))
    assert main(["study", "--quick", "--config", str(config), "--out", str(tmp_path / "local")]) == 0
    # A cache of its own: the Ray tasks render and extract everything again (the local Ray
    # instance's workers inherit this environment).
    monkeypatch.setenv("YCBGAP_CACHE_DIR", str(tmp_path / "cache-ray"))
    assert main(["study", "--quick", "--config", str(config), "--out", str(tmp_path / "ray"),
                 "--ray", "local"]) == 0
    assert any((tmp_path / "cache-ray" / "study").glob("*.npz"))  # the tasks did the work
    assert _results(tmp_path / "ray") == _results(tmp_path / "local")


@pytest.mark.parametrize("sweep", [[], ["--sweep", "table_albedo=0.3"]])
def test_ray_missing_is_one_line_before_any_render(tmp_path, monkeypatch, capsys, sweep):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails, as where it is not installed
    monkeypatch.setenv("YCBGAP_CACHE_DIR", str(tmp_path / "cache"))
    config = tmp_path / "small.json"
    config.write_text(json.dumps(SMALL))
    assert main(["study", "--quick", "--config", str(config), "--out", str(tmp_path / "out"),
                 "--ray", "local", *sweep]) == 2
    err = capsys.readouterr().err.strip()
    assert "pip install 'ray" in err and len(err.splitlines()) == 1
    assert not list((tmp_path / "cache").glob("*/*"))  # nothing rendered or cached


def test_an_empty_ray_address_is_refused_before_any_work(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["study", "--quick", "--out", str(tmp_path / "out"), "--ray", " "])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "--ray" in err and "cluster address" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_sweep_renders_the_turntable_again_only_for_a_value_that_changes_it(tmp_path, monkeypatch):
    monkeypatch.setenv("YCBGAP_CACHE_DIR", str(tmp_path / "cache"))
    turntables = []
    cameras_for = frames.cameras_for

    def counted(job):  # every render of a job's views (frames.run_job) asks for its cameras first
        if job.kind == "turntable":
            turntables.append((job.keys, job.background))
        return cameras_for(job)

    monkeypatch.setattr(frames, "cameras_for", counted)
    config = tmp_path / "small.json"
    config.write_text(json.dumps(SMALL))
    out = tmp_path / "sweep"
    # The Kinect's exposure target moves the in-scene chart (and with it the fitted fixes,
    # the augmentation of the turntable's training views included), not the turntable; the
    # background changes the turntable's surroundings.
    assert main(["study", "--quick", "--config", str(config), "--out", str(out), "--sweep",
                 "sensor_params.kinect_v1.exposure.target=0.1,0.4", "background=void"]) == 0
    folders = ["baseline", "sensor_params.kinect_v1.exposure.target=0.1",
               "sensor_params.kinect_v1.exposure.target=0.4", "background=void"]
    spans = [json.loads((out / f / "results.json").read_text())["results"]["calibration"]["augmentation_span"]
             for f in folders]
    assert len({json.dumps(s, sort_keys=True) for s in spans[:3]}) == 3  # the fixes did move
    objects = [(k,) for k in SMALL["objects"]]
    assert sorted(turntables) == sorted([(k, "room") for k in objects] + [(k, "void") for k in objects])
