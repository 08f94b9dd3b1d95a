"""``ycbgap dataset``: generate a BOP dataset of many scenes from a configuration file, resume
it, verify it against its manifest and repair it."""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from benchmarks.dataset import load_config, repair_dataset, run_dataset, verify_dataset

from .common import add_allow_untextured, add_sensor_profile, dataset_with_profile, out_dir, positive_int, ray_address


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "dataset", help="generate, resume, verify or repair a BOP dataset of many scenes",
        description="Generate the scenes a configuration file (TOML or YAML) describes into a "
                    "BOP dataset with a manifest. Scene i depends only on the configuration "
                    "and i, so the output is identical whatever --workers, the back end or "
                    "the interruptions; rerunning the same command skips complete scenes. "
                    "--verify DIR re-hashes every scene against the manifest; --repair "
                    "regenerates the missing or corrupt ones.")
    parser.add_argument("--config", type=Path, metavar="FILE",
                        help="dataset configuration (.toml, .yaml); see benchmarks/dataset/config.py")
    parser.add_argument("--out", type=out_dir, metavar="DIR", help="dataset root")
    parser.add_argument("--workers", type=positive_int, default=1, metavar="N",
                        help="local worker processes, one renderer each (default 1); with "
                             "--ray local, the CPUs of the local Ray instance")
    parser.add_argument("--ray", type=ray_address, default=None, metavar="ADDRESS",
                        help="run one Ray task per scene: 'auto' (the cluster this machine "
                             "belongs to), an address such as ray://head:10001, or 'local' "
                             "(start a local instance)")
    parser.add_argument("--gpus-per-task", type=float, default=0.0, metavar="F",
                        help="GPUs each Ray rendering task asks for (default 0)")
    parser.add_argument("--verify", type=Path, default=None, metavar="DIR",
                        help="re-hash the dataset DIR against its manifest; exit 1 if any "
                             "scene is missing or corrupt")
    parser.add_argument("--repair", action="store_true",
                        help="with --verify: regenerate the missing and corrupt scenes")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_sensor_profile(parser)
    add_allow_untextured(parser)
    parser.set_defaults(func=run)


def _bar(args):
    if args.no_progress:
        return None
    # rate_noinv_fmt: always scenes per second (tqdm would switch to s/scene below 1/s)
    fmt = ("{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, "
           "{rate_noinv_fmt}]")
    return lambda total: tqdm(total=total, unit="scene", desc="dataset", file=sys.stderr,
                              smoothing=0.1, dynamic_ncols=True, bar_format=fmt)


def _options(args) -> dict:
    return {"workers": args.workers, "backend": "local" if args.ray is None else "ray",
            "ray_address": args.ray or "local", "gpus_per_task": args.gpus_per_task,
            "progress": _bar(args)}


def _print_summary(summary, out: Path) -> None:
    t = summary.mean_timings()
    print(f"{summary.generated} scene(s) generated, {summary.skipped} already complete, "
          f"{len(summary.failed)} failed, in {summary.wall_s:.1f} s "
          f"({summary.scenes_per_s:.2f} scenes/s)")
    if t:
        split = ", ".join(f"{k} {t[k]:.3f}" for k in ("simulate", "render", "write", "hash", "other"))
        print(f"  mean per scene (s, in a worker): {split}; total {t['total']:.3f}")
    for index, message in sorted(summary.failed.items()):
        print(f"  scene {index:06d} failed: {message}")
    print(f"{'complete' if summary.complete else 'incomplete'}: {out} (manifest {out / 'manifest.json'})")


def _verify(args) -> int:
    if args.repair:
        report, summary = repair_dataset(args.verify, **_options(args))
    else:
        _, report = verify_dataset(args.verify)
    print(f"{len(report.ok)} scene(s) match the manifest")
    for name in ("missing", "corrupt", "unrecorded"):
        bad = getattr(report, name)
        if bad:
            print(f"{name}: {len(bad)} scene(s): {', '.join(f'{i:06d}' for i in bad)}")
    if report.meshes_changed:
        print(f"meshes changed since the dataset was made: {', '.join(report.meshes_changed)}")
    if args.repair:
        _print_summary(summary, Path(args.verify))
        return 0 if summary.complete and not summary.failed else 1
    return 1 if report.bad or report.meshes_changed else 0


def run(args) -> int:
    if args.repair and args.verify is None:
        raise ValueError("--repair goes with --verify DIR")
    if args.verify is not None:
        if args.config is not None or args.out is not None or args.sensor_profile is not None:
            raise ValueError("--verify DIR reads the configuration from DIR's manifest: "
                             "leave out --config, --out and --sensor-profile")
        return _verify(args)
    if args.config is None or args.out is None:
        raise ValueError("give --config FILE and --out DIR (or --verify DIR)")
    config = dataset_with_profile(load_config(args.config), args)  # every problem named before any work
    summary = run_dataset(config, args.out, **_options(args))
    _print_summary(summary, Path(args.out))
    return 0 if summary.complete and not summary.failed else 1
