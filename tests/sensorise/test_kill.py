"""A sensorise run killed (SIGKILL, workers included) at random moments leaves only whole
frames, and the same run resumed gives the bytes of an uninterrupted one."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sensorise_standin import SLEEP_ENV, make_train_pbr, slow_sensorise

from benchmarks.sensorise import sensorise_dataset, verify
from benchmarks.sensorise.writer import FRAME_JSON, frame_hash

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SCENE = "train_pbr/000000"
#: Frames of the killed run: enough that three kills, each after at least one more frame,
#: land before the last (two workers finish frames in pairs).
FRAMES = 12


def tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name != ".lock"}


def _done(out: Path) -> list[int]:
    folder = out / SCENE / Path(FRAME_JSON).parent
    return sorted(int(p.stem) for p in folder.glob("*.json")) if folder.is_dir() else []


@pytest.mark.slow
def test_sigkill_part_way_then_resume(tmp_path):
    dataset = make_train_pbr(tmp_path / "in", frames=FRAMES)
    ref = tmp_path / "ref"
    sensorise_dataset(dataset, ref, "kinect_v1", seed=3, transform=slow_sensorise)
    out = tmp_path / "killed"
    code = ("import sys; from sensorise_standin import slow_sensorise; "
            "from benchmarks.sensorise import sensorise_dataset; "
            f"sensorise_dataset({str(dataset)!r}, {str(out)!r}, 'kinect_v1', seed=3, workers=2, "
            "transform=slow_sensorise)")
    env = {**os.environ, SLEEP_ENV: "0.4",
           "PYTHONPATH": os.pathsep.join([str(REPO), str(HERE), os.environ.get("PYTHONPATH", "")])}
    rng = random.Random(7)
    for _ in range(3):
        proc = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, env=env,
                                start_new_session=True, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        goal = min(FRAMES - 4, len(_done(out)) + 1)
        deadline = time.monotonic() + 120
        while len(_done(out)) < goal and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 0.3))
        os.killpg(proc.pid, signal.SIGKILL)  # the run and its workers, as a crash would
        proc.wait()
        for im in _done(out):  # every frame with its record is whole and as the reference's
            assert frame_hash(out / SCENE, im) == frame_hash(ref / SCENE, im)
    assert 0 < len(_done(out)) < FRAMES
    summary = sensorise_dataset(dataset, out, "kinect_v1", seed=3, transform=slow_sensorise)
    assert summary.complete and summary.skipped == FRAMES - summary.generated
    assert verify(out).good
    assert tree(out) == tree(ref)
