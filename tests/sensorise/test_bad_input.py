"""Bad input to ``ycbgap sensorise`` through the command line: one line naming the file or
option, exit status 2, and nothing written (a fresh --out is not made; an --out holding an
earlier run keeps every byte, manifest included)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from sensorise_standin import make_train_pbr, standin_sensorise

from benchmarks.cli import main
from benchmarks.sensorise import read_manifest, sensorise_dataset, verify


def tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def earlier_run(tmp_path_factory) -> Path:
    """An output folder holding a complete earlier run."""
    base = tmp_path_factory.mktemp("earlier")
    out = base / "out"
    sensorise_dataset(make_train_pbr(base / "in", frames=2), out, "xtion",
                      transform=standin_sensorise)
    return out


def _bad(tmp_path: Path, case: str) -> Path:
    root = tmp_path / case
    if case == "no depth":
        return make_train_pbr(root, frames=2, depth=False)
    if case == "sizes differ":
        return make_train_pbr(root, frames=2, depth_size=(40, 64))
    if case == "beyond range":
        # 1.2 m written as if depth_scale were 1 mm but declared 0.1 mm: read as 0.12 m;
        # here the reverse: 1.2 m stored in 0.1 mm units, declared as 10 mm: 120 m
        raw = make_train_pbr(root, frames=2, depth_scale=0.1)
        cams = root / "train_pbr" / "000000" / "scene_camera.json"
        cams.write_text(cams.read_text().replace('"depth_scale": 0.1', '"depth_scale": 10.0'))
        return raw
    raise AssertionError(case)


CASES = {
    "no depth": ["train_pbr/000000: no depth/ folder", "needs a depth image per frame"],
    "sizes differ": ["depth/000000.png: depth is 64 x 40 pixels, the colour image is 64 x 48"],
    "beyond range": ["depth/000000.png: every depth", "lies outside xtion's range of 0.4 to 6.5 m",
                     "depth_scale 10 mm per unit", "scene_camera.json, image 0: check depth_scale"],
}


def _error(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    return lines[0]


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_dataset_is_one_named_line_and_nothing_is_written(case, earlier_run, tmp_path, capsys):
    dataset = _bad(tmp_path, case)
    fresh = tmp_path / "fresh"
    assert main(["sensorise", "--in", str(dataset), "--sensor", "xtion", "--out", str(fresh)]) == 2
    line = _error(capsys)
    assert line.startswith("ycbgap sensorise: error: ")
    for part in CASES[case]:
        assert part in line, line
    assert not fresh.exists()
    # into a folder holding an earlier run: every byte of it kept, manifest included
    out = tmp_path / "out"
    shutil.copytree(earlier_run, out)
    before = tree(out)
    assert main(["sensorise", "--in", str(dataset), "--sensor", "xtion", "--out", str(out)]) == 2
    _error(capsys)
    assert tree(out) == before


def test_an_unknown_sensor(earlier_run, tmp_path, capsys):
    dataset = make_train_pbr(tmp_path / "in", frames=1)
    out = tmp_path / "out"
    shutil.copytree(earlier_run, out)
    before = tree(out)
    assert main(["sensorise", "--in", str(dataset), "--sensor", "kinect_v3", "--out", str(out)]) == 2
    line = _error(capsys)
    assert line == ("ycbgap sensorise: error: --sensor must be one of kinect_v1, xtion, "
                    "kinect_v2, got 'kinect_v3'")
    assert tree(out) == before


def test_a_folder_that_is_no_dataset(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["sensorise", "--in", str(tmp_path / "empty"), "--sensor", "kinect_v1",
                 "--out", str(tmp_path / "out")]) == 2
    assert "not a dataset ycbgap sensorise reads" in _error(capsys)
    assert main(["sensorise", "--in", str(tmp_path / "nothing"), "--sensor", "kinect_v1",
                 "--out", str(tmp_path / "out")]) == 2
    assert "no such file or folder" in _error(capsys)
    assert not (tmp_path / "out").exists()


def test_a_bad_frame_part_way_stops_the_run_with_whole_frames_kept(tmp_path):
    """A frame whose depth differs in size from its colour, after two good ones: the run
    stops on it naming the file; the good frames are whole and recorded, nothing of it."""
    dataset = make_train_pbr(tmp_path / "in", frames=3)
    odd = make_train_pbr(tmp_path / "odd", frames=3, depth_size=(40, 64))
    scene = "train_pbr/000000"
    shutil.copy(odd / scene / "depth" / "000002.png", dataset / scene / "depth" / "000002.png")
    out = tmp_path / "out"
    with pytest.raises(ValueError, match="depth/000002.png: depth is 64 x 40 pixels"):
        sensorise_dataset(dataset, out, "kinect_v1", transform=standin_sensorise)
    assert not (out / ".partial").exists()
    assert not list((out / scene).rglob("000002*"))
    assert sorted(read_manifest(out)["frames"]) == [f"{scene}/000000", f"{scene}/000001"]
    report = verify(out)
    assert len(report.ok) == 2 and not report.corrupt and not report.stale_scenes
