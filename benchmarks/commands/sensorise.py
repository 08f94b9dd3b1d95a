"""``ycbgap sensorise``: a sensor's depth and colour artefacts on an existing RGB-D dataset,
written as a BOP set with a manifest; resumable, and checked by ``--verify``."""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from benchmarks.evaluate.models import load_models, main_model
from benchmarks.realism.frames import parse_intrinsics
from benchmarks.sensorise import SENSORS, sensorise_dataset, verify
from benchmarks.sensorise.consistency import Scenes, check_native, table_lines

from .common import add_ycb_root, env_ycb_root, non_negative_int, out_dir, positive_int
from .recognize import segmentation_params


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
    native = parser.add_argument_group(
        "against the native path (--check-native)",
        "render --scenes scenes through --sensor natively and ideally, sensorise the ideal "
        "ones, and compare the two: realism signatures, and with --models recognition "
        "accuracy (OUT/consistency.json)")
    native.add_argument("--check-native", action="store_true",
                        help="run the check instead of sensorising --in")
    native.add_argument("--scenes", type=positive_int, default=3, metavar="N",
                        help="scenes, seeds --scene-seed .. --scene-seed + N - 1 (default 3)")
    native.add_argument("--scene-seed", type=non_negative_int, default=0, metavar="S",
                        help="the first scene's seed (default 0)")
    native.add_argument("--views", type=positive_int, default=2, metavar="V",
                        help="tripod views per scene (default 2)")
    native.add_argument("--objects", type=positive_int, default=5, metavar="K",
                        help="objects per scene (default 5)")
    native.add_argument("--names", default=None, metavar="a,b,c",
                        help="classes to draw the objects from (default: a --models set's "
                             "classes, else the catalogue)")
    native.add_argument("--models", type=Path, default=None, metavar="DIR",
                        help="a saved model set (ycbgap study --save-models) to compare "
                             "recognition accuracy with")
    native.add_argument("--control", action="store_true",
                        help="also render the native scenes again with other noise and compare "
                             "them with the native ones the same way: how far two native "
                             "renders differ by chance")
    add_ycb_root(native)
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


def _names(args) -> tuple[str, ...]:
    if args.names:
        return tuple(n.strip() for n in args.names.split(",") if n.strip())
    if args.models is not None:
        return tuple(main_model(load_models(args.models)).classes)
    return ()


def _check_native(args) -> int:
    if args.input is not None or args.verify:
        raise ValueError("--check-native renders its own scenes: leave out --in and --verify")
    if args.sensor is None:
        raise ValueError(f"give --sensor, one of {', '.join(SENSORS)}")
    root = args.ycb_root or env_ycb_root()
    scenes = Scenes(tuple(range(args.scene_seed, args.scene_seed + args.scenes)),
                    args.objects, args.views, _names(args), None if root is None else str(root))
    params = segmentation_params("real", False) if args.models is not None else None
    doc = check_native(args.sensor, scenes, args.out, seed=args.seed, models=args.models,
                       segmentation=params, workers=args.workers, control=args.control)
    print("\n".join(table_lines(doc)))
    print(f"wrote {args.out / 'consistency.json'}")
    return 0


def run(args) -> int:
    if args.out is None:
        raise ValueError("give --out DIR (with --in DATASET and --sensor, or with --verify)")
    if args.check_native:
        return _check_native(args)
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
