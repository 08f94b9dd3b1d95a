"""``ycbgap bench render`` runs and reports what it promises (a smoke test, not a timing)."""

from __future__ import annotations

import json

import pytest

from benchmarks.cli import main

pytestmark = pytest.mark.slow


def test_bench_render_json(capsys):
    assert main(["bench", "render", "--repeats", "1", "--objects", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["image"] == [640, 480] and result["ideal"]["median_ms"] > 0
    assert set(result["sensors"]) == {"ycb_rig", "kinect_v1", "kinect_v2"}
    stages = result["sensors"]["kinect_v1"]["stages_ms"]
    assert {"ir_shadow", "correlation_window", "axial_noise", "white_balance"} <= set(stages)
    assert result["kinect_v1_depth_png_chain"]["median_ms"] > 0
    cpu = result["kinect_v1_depth_stages_cpu_ms"]
    assert {"ir_shadow", "lateral_noise", "dark_dropout", "correlation_window"} <= set(cpu)
    assert result["kinect_v1_depth_chain_cpu"]["median_ms"] >= 0.9 * sum(cpu.values()) > 0
