"""``ycbgap bench sensorise``: frames per second per core of ``ycbgap sensorise``, end to end
(read, derive, chains, write), depth alone and with colour, at 640x480; where a frame's time
goes; and the peak memory of runs over a few and over many frames (streamed: it must not grow).

Baselines measured in the same run: the Kinect v1 depth-PNG chain alone
(:func:`render.kinect_v1_depth_chain`) and the colour stages alone
(:func:`render.colour.pipeline.simulate_colour`); the outside reference is simkinect's
published cost per frame (:data:`benchmarks.bench.render.SIMKINECT_REFERENCE_MS`, quoted).
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import imageio.v3 as iio
import numpy as np
from threadpoolctl import threadpool_limits

from benchmarks.sensorise.readers import open_input
from benchmarks.sensorise.run import sensorise_task
from render import default_cameras, get_sensor, scene_from_settled
from render.bop import to_uint16_mm
from render.colour.pipeline import simulate_colour
from render.depth_png import kinect_v1_depth_chain
from render.lighting import lab
from render.renderer import SceneRenderer
from sim import Catalogue, compose_scene, drop_scene

from ..commands.common import add_ycb_root, env_ycb_root
from .render import SIMKINECT_REFERENCE_MS

#: Aims of the sensorise command per 640x480 frame on one core, end to end: depth alone,
#: depth and colour.
DEPTH_FPS_AIM, COLOUR_FPS_AIM = 25.0, 10.0
#: BlenderProc's train_pbr depth unit, millimetres (the layout the bench writes its input in).
TRAIN_PBR_DEPTH_SCALE = 0.1


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sensorise", help="frames per second of `ycbgap sensorise` per core, and its memory",
        description="Render one ideal 640x480 frame of a settled 5-object scene, write it N "
                    "times as a BlenderProc train_pbr set (jpg colour, depth PNG at 0.1 mm), "
                    "then time `ycbgap sensorise`'s per-frame work (read, derive, chains, "
                    "write) in this process on one thread, depth alone and with colour, per "
                    "sensor; the Kinect v1 depth-PNG chain and the colour stages alone are the "
                    "baselines of the same run. Peak memory: the whole command in a fresh "
                    "process on --frames and on 4x as many frames.")
    add_ycb_root(parser)
    parser.add_argument("--frames", type=int, default=8, help="frames per timed set (default 8)")
    parser.add_argument("--sensors", nargs="+", default=["kinect_v1", "xtion", "kinect_v2"])
    parser.add_argument("--no-memory", action="store_true", help="skip the memory runs")
    parser.add_argument("--json", action="store_true", help="print JSON for machines")
    parser.set_defaults(func=run)


def ideal_frame(ycb_root) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One ideal 640x480 view of a settled 5-object scene under the lab's light: (H, W, 3)
    uint8 colour (the lit pass), (H, W) float32 depth in metres, (3, 3) K."""
    catalogue = Catalogue.from_root(ycb_root)
    settled = drop_scene(compose_scene(catalogue, 5, seed=0), catalogue)
    scene = scene_from_settled(settled, catalogue, lighting=lab())
    k = get_sensor("kinect_v1").rgb_intrinsics
    with SceneRenderer(scene, k.width, k.height) as renderer:
        renderer.set_view(k, default_cameras("kinect_v1", 1, seed=0)[0].pose)
        rgb = renderer.colour()
        depth = renderer.labels_and_depth()[1]
    K = np.array([[k.fx, 0, k.cx], [0, k.fy, k.cy], [0, 0, 1]])  # noqa: N806
    return rgb, depth.astype(np.float32), K


def write_train_pbr(folder: Path, rgb: np.ndarray | None, depth: np.ndarray, K: np.ndarray,  # noqa: N803
                    frames: int) -> Path:
    """``frames`` copies of one frame in BlenderProc's train_pbr layout under ``folder``
    (colour omitted when ``rgb`` is None); returns the scene folder."""
    scene = folder / "train_pbr" / "000000"
    (scene / "depth").mkdir(parents=True)
    png = to_uint16_mm(depth, TRAIN_PBR_DEPTH_SCALE)
    camera = {"cam_K": K.ravel().tolist(), "depth_scale": TRAIN_PBR_DEPTH_SCALE}
    if rgb is not None:
        (scene / "rgb").mkdir()
    for im in range(frames):
        iio.imwrite(scene / "depth" / f"{im:06d}.png", png)
        if rgb is not None:
            iio.imwrite(scene / "rgb" / f"{im:06d}.jpg", rgb, quality=95)
    (scene / "scene_camera.json").write_text(json.dumps({str(im): camera for im in range(frames)}))
    return scene


def time_frames(dataset: Path, out: Path, sensor: str) -> dict:
    """Every frame of ``dataset`` through :func:`benchmarks.sensorise.run.sensorise_task` in
    this process on one thread: median wall and CPU milliseconds per frame and per part,
    the first frame (compilation, caches) left out."""
    payload = {"input": str(dataset), "intrinsics": None, "sensor": sensor, "seed": 0,
               "transform": None, "depth_scale": get_sensor(sensor).depth_scale}
    walls, cpus, parts = [], [], []
    with threadpool_limits(1):
        for ref in open_input(dataset).refs():
            t: dict[str, float] = {}
            wall, cpu = time.perf_counter(), time.process_time()
            sensorise_task(payload, str(out), ref, t)
            walls.append(time.perf_counter() - wall)
            cpus.append(time.process_time() - cpu)
            parts.append(t)
    walls, cpus, parts = walls[1:] or walls, cpus[1:] or cpus, parts[1:] or parts
    ms = {k: statistics.median(p[k] for p in parts) * 1e3 for k in parts[0]}
    cpu_ms = statistics.median(cpus) * 1e3
    return {"wall_ms": statistics.median(walls) * 1e3, "cpu_ms": cpu_ms,
            "fps_per_core": 1e3 / cpu_ms, "parts_ms": ms, "frames": len(walls)}


def baselines(rgb: np.ndarray, depth: np.ndarray, K: np.ndarray, repeats: int) -> dict:  # noqa: N803
    """CPU milliseconds (median) of the Kinect v1 depth-PNG chain alone and of the Kinect
    v1's colour stages alone on the same frame, one thread."""
    sensor = get_sensor("kinect_v1")
    png = to_uint16_mm(depth)
    shading = np.ones(depth.shape, np.float32)  # the image as albedo under unit shading

    def cpu_ms(fn) -> float:
        fn()  # compile, fill caches
        runs = []
        for _ in range(repeats):
            start = time.process_time()
            fn()
            runs.append(time.process_time() - start)
        return statistics.median(runs) * 1e3

    with threadpool_limits(1):
        return {"kinect_v1_depth_png_chain_ms": cpu_ms(lambda: kinect_v1_depth_chain(png, K, seed=0)),
                "kinect_v1_colour_stages_ms": cpu_ms(lambda: simulate_colour(rgb, shading, sensor, 0))}


def peak_memory_mb(dataset: Path, out: Path, sensor: str) -> float:
    """Peak resident memory, MB, of ``ycbgap sensorise`` on ``dataset`` in a fresh process
    (one worker; the largest of the command and its worker)."""
    cmd = [sys.executable, "-m", "benchmarks.cli", "sensorise", "--in", str(dataset), "--sensor",
           sensor, "--out", str(out), "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"ycbgap sensorise failed on {dataset}: {proc.stderr.read().decode()[-400:]}")
    return usage.ru_maxrss / 1024  # kilobytes on Linux


def _measure(args) -> dict:
    if args.frames < 2:
        raise ValueError(f"--frames must be at least 2, got {args.frames}")
    load_before = os.getloadavg()
    rgb, depth, K = ideal_frame(args.ycb_root or env_ycb_root())  # noqa: N806
    result: dict = {"image": [640, 480], "frames": args.frames, "sensors": {},
                    "baselines": baselines(rgb, depth, K, repeats=max(5, args.frames)),
                    "simkinect_reference_ms": SIMKINECT_REFERENCE_MS}
    with tempfile.TemporaryDirectory(prefix="ycbgap-bench-sensorise-") as tmp:
        tmp = Path(tmp)
        inputs = {"depth": write_train_pbr(tmp / "depth", None, depth, K, args.frames),
                  "depth+colour": write_train_pbr(tmp / "colour", rgb, depth, K, args.frames)}
        for sensor in args.sensors:
            result["sensors"][sensor] = {kind: time_frames(folder, tmp / f"out-{sensor}-{kind}", sensor)
                                         for kind, folder in inputs.items()}
        if not args.no_memory:
            many = write_train_pbr(tmp / "many", rgb, depth, K, 4 * args.frames)
            result["peak_memory_mb"] = {
                args.frames: peak_memory_mb(inputs["depth+colour"], tmp / "mem-few", "kinect_v1"),
                4 * args.frames: peak_memory_mb(many, tmp / "mem-many", "kinect_v1")}
    result["load_average"] = {"before": load_before, "after": os.getloadavg()}
    result["peak_rss_mb_this_process"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return result


def _print(result: dict) -> None:
    base = result["baselines"]
    print(f"ycbgap sensorise per 640x480 frame, one thread (median of {result['frames'] - 1} frames, "
          "the first left out); CPU ms, frames/s per core")
    print(f"  baselines: Kinect v1 depth-PNG chain alone {base['kinect_v1_depth_png_chain_ms']:.1f} ms, "
          f"colour stages alone {base['kinect_v1_colour_stages_ms']:.1f} ms; simkinect (quoted) "
          f"{result['simkinect_reference_ms']:.0f} ms")
    chain = base["kinect_v1_depth_png_chain_ms"]
    for sensor, kinds in result["sensors"].items():
        for kind, r in kinds.items():
            aim = DEPTH_FPS_AIM if kind == "depth" else COLOUR_FPS_AIM
            parts = ", ".join(f"{k} {v:.1f}" for k, v in r["parts_ms"].items())
            print(f"  {sensor:9s} {kind:12s} {r['cpu_ms']:6.1f} ms = {r['fps_per_core']:5.1f} fps "
                  f"(aim {aim:.0f}: {'met' if r['fps_per_core'] >= aim else 'missed'}); "
                  f"{r['cpu_ms'] / chain:.2f}x the depth chain alone, "
                  f"simkinect / this {result['simkinect_reference_ms'] / r['cpu_ms']:.0f}x; wall ms: {parts}")
    if "peak_memory_mb" in result:
        mem = ", ".join(f"{n} frames {mb:.0f} MB" for n, mb in result["peak_memory_mb"].items())
        print(f"  peak memory of the command (kinect_v1, colour): {mem}")
    load = result["load_average"]
    print(f"  load average before/after: {load['before'][0]:.1f} / {load['after'][0]:.1f}")


def run(args) -> int:
    result = _measure(args)
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        _print(result)
    return 0
