"""Smoke test of ``ycbgap bench sensorise --json`` on a few frames."""

from __future__ import annotations

import json

import pytest

from benchmarks.cli import main


@pytest.mark.slow
def test_bench_sensorise_json(capsys):
    assert main(["bench", "sensorise", "--frames", "3", "--sensors", "kinect_v1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    runs = result["sensors"]["kinect_v1"]
    assert set(runs) == {"depth", "depth+colour"}
    for r in runs.values():
        assert r["frames"] == 2 and r["cpu_ms"] > 0 and r["fps_per_core"] == pytest.approx(1e3 / r["cpu_ms"])
        assert set(r["parts_ms"]) == {"read", "sensorise", "write"}
    # colour costs more than depth alone; the baselines were measured in the same run
    assert runs["depth+colour"]["cpu_ms"] > runs["depth"]["cpu_ms"]
    assert result["baselines"]["kinect_v1_depth_png_chain_ms"] > 0
    few, many = (result["peak_memory_mb"][k] for k in ("3", "12"))
    assert many < 1.25 * few  # streamed: 4x the frames, not 4x the memory


def test_bench_sensorise_refuses_one_frame(capsys):
    assert main(["bench", "sensorise", "--frames", "1"]) == 2
    assert "--frames must be at least 2" in capsys.readouterr().err
