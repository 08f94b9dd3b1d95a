"""``ycbgap sensorise``: a sensor's depth and colour artefacts on an existing RGB-D dataset,
written as a BOP set with a manifest; resumable, and checked by ``--verify``."""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from benchmarks.realism.frames import parse_intrinsics
from benchmarks.sensorise import SENSORS, sensorise_dataset, verify

from .common import non_negative_int, out_dir, positive_int


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sensorise", help="put a sensor's artefacts on an existing RGB-D dataset (BOP out)",
        description="Run a sensor's depth and colour chains on every frame of an RGB-D "
                    "dataset (BOP, BlenderProc's train_pbr included; TUM or Open3D folders; "
                    ".npz files with depth in metres, K and optionally rgb) and write a BOP "
                    "set: the sensor's depth and colour, its intrinsics and depth scale, a "
                    "valid/ mask of the new depth, the ground truth carried over, and a "
                    "manifest. Frame f depends only on the input frame, the sensor, --seed "
                    "and f's name, so the bytes are the same whatever --workers or the back "
                    "end; rerunning the same command skips the frames already made. See "
                    "benchmarks/sensorise/README.md.")
    parser.add_argument("--in", dest="input", type=Path, metavar="DATASET",
                        help="the dataset: a BOP root, split or scene; a TUM or Open3D folder; "
                             "a folder of .npz files (or one); <name>_depth.npy files")
    parser.add_argument("--sensor", metavar="NAME",
                        help=f"the sensor to put on the frames: {', '.join(SENSORS)}")
    parser.add_argument("--out", type=out_dir, metavar="DIR", help="the output BOP set")
    parser.add_argument("--seed", type=non_negative_int, default=0, metavar="S",
                        help="run seed (default 0); each frame's seed comes from it and the "
                             "frame's name")
    parser.add_argument("--workers", type=positive_int, default=1, metavar="N",
                        help="local worker processes (default 1); with --ray local, the CPUs "
                             "of the local Ray instance")
    parser.add_argument("--ray", default=None, metavar="ADDRESS",
                        help="one Ray task per frame: 'auto' (the cluster this machine belongs "
                             "to), an address such as ray://head:10001, or 'local'")
    parser.add_argument("--intrinsics", default=None, metavar="FX,FY,CX,CY",
                        help="the camera of a TUM folder that has no intrinsics file and no "
                             "TUM sequence name")
    parser.add_argument("--verify", action="store_true",
                        help="re-hash every frame of --out against its manifest (after the "
                             "run, when --in is given); exit 1 if any is missing or corrupt")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def _bar(args):
    if args.no_progress:
        return None
    return lambda total: tqdm(total=total, unit="frame", desc="sensorise", file=sys.stderr,
                              smoothing=0.1, dynamic_ncols=True)


def _verify(out: Path) -> int:
    report = verify(out)
    print(f"{len(report.ok)} of {report.count} frame(s) match the manifest")
    for name in ("missing", "corrupt", "unrecorded"):
        bad = getattr(report, name)
        if bad:
            print(f"{name}: {len(bad)} frame(s): {', '.join(bad[:10])}"
                  f"{' ...' if len(bad) > 10 else ''}")
    if report.stale_scenes:
        print(f"scene files out of date: {', '.join(report.stale_scenes)} (rerun the command)")
    return 0 if report.good else 1


def run(args) -> int:
    if args.out is None:
        raise ValueError("give --out DIR (with --in DATASET and --sensor, or with --verify)")
    if args.input is None:
        if not args.verify:
            raise ValueError("give --in DATASET and --sensor (or --verify to check --out)")
        return _verify(args.out)
    if args.sensor is None:
        raise ValueError(f"give --sensor, one of {', '.join(SENSORS)}")
    if args.ray is not None and args.workers != 1 and args.ray != "local":
        raise ValueError("--workers goes with local processes or --ray local; a cluster "
                         "(--ray ADDRESS) runs one task per frame on its own CPUs")
    intrinsics = None if args.intrinsics is None else parse_intrinsics(args.intrinsics)
    summary = sensorise_dataset(
        args.input, args.out, args.sensor, seed=args.seed, workers=args.workers,
        backend="local" if args.ray is None else "ray", ray_address=args.ray or "local",
        intrinsics=intrinsics, progress=_bar(args))
    print(f"{summary.generated} frame(s) sensorised, {summary.skipped} already there, of "
          f"{summary.count}, in {summary.wall_s:.1f} s ({summary.frames_per_s:.2f} frames/s): "
          f"{args.out}")
    if args.verify:
        return _verify(args.out)
    return 0 if summary.complete else 1
