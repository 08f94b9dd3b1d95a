"""The Kinect v1 model on what it was not tuned on.

Its constants were set on the TUM frame and on the realism command's desk views (seeds 0 and
1, ``docs/realism.md``). Checked here: the real TUM frame's own geometry through the depth-PNG
chain, and the study's tripod views of table scenes drawn from other seeds, judged against
the three reference frames (NYU raw and SUN RGB-D took no part in tuning) by the scorecard's
one rule (``benchmarks/realism/judge.py``).
"""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from benchmarks.realism.frames import SimulationPlan, simulated_frames
from benchmarks.realism.judge import builtin_ranges, judge
from benchmarks.realism.signatures import depth_signatures
from render.bop import to_uint16_mm
from render.depth_png import kinect_v1_depth_chain
from render.sensors import get_sensor
from sim.camera import Intrinsics

TUM = Intrinsics(640, 480, 517.3, 516.5, 318.6, 255.3)

#: Depth signatures the model reproduces on scenes it was not tuned on.
HELD = ("C", "gap_2.0_2.25_mm", "gap_3.0_3.5_mm", "sd9_2.5_mm", "sd9_3.0_mm", "acf_1",
        "missing", "missing_edge", "missing_else", "hole_shadow_side", "hole_other_side")


def _depth_sig(depth, k: Intrinsics) -> dict:
    return depth_signatures(depth, k.fx, k.fy, k.cx, k.cy)


def _inside(name: str, value: float) -> bool:
    return judge(value, builtin_ranges([name])[name]) == "ok"


@pytest.mark.parametrize("registered", [False, True])
def test_png_chain_on_the_real_tum_geometry_keeps_the_devices_levels(tum_dir, registered):
    # The real frame's own depth as the ideal input: the levels are the device's (C 342-351
    # in the real frames), however the chain is run.
    real = iio.imread(tum_dir / "depth.png").astype(np.float32) / 5000.0
    out = kinect_v1_depth_chain(to_uint16_mm(real), TUM, seed=0, registered=registered)
    c = _depth_sig(out / 1000.0, TUM)["C"]
    assert 342 * 0.97 < c < 351 * 1.03


@pytest.fixture(scope="module")
def tripod_frames(ycb_root):
    plan = SimulationPlan(sensor="kinect_v1", scenes=3, views=1, objects=5, seed=10,
                          ycb_root=str(ycb_root), table_views="tripod")
    frames = simulated_frames(plan, get_sensor("kinect_v1").rgb_intrinsics)
    return [f for f in frames if f.kind == "table"]


@pytest.mark.slow
def test_depth_signatures_hold_on_tripod_scenes_of_other_seeds(tripod_frames):
    sigs = [_depth_sig(f.depth, f.intrinsics) for f in tripod_frames]
    assert len(sigs) == 3
    outside = {}
    for name in HELD:
        median = float(np.nanmedian([s[name] for s in sigs]))
        if not _inside(name, median):
            outside[name] = median
    assert not outside, f"outside the reference frames' widened range: {outside}"
    # the edge band in particular: real 0.24-0.30 (docs/references.md)
    band = float(np.median([s["missing_edge"] for s in sigs]))
    assert 0.18 < band < 0.40
