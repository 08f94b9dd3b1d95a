"""``ycbgap study``: the domain-gap study, from scenes to a report a researcher can cite."""

from __future__ import annotations

from pathlib import Path

from .common import (
    add_sensor_profile,
    add_ycb_root,
    non_negative_int,
    out_dir,
    positive_int,
    ray_address,
    study_with_profile,
)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "study", help="run the YCB-rig-to-Kinect domain-gap study and write a report",
        description="Scenario 1 (train and test on the simulated YCB rig) against scenario 2 "
                    "(test on simulated Kinects), where the gap comes from, and which colour fix "
                    "wins back how much. Writes OUT/report.md, OUT/results.json and figures. "
                    "Features are cached, so a rerun only recomputes what changed.")
    parser.add_argument("--out", type=out_dir, required=True, metavar="DIR")
    parser.add_argument("--quick", action="store_true",
                        help="every section at reduced size (what `make demo` runs)")
    add_ycb_root(parser)
    parser.add_argument("--config", type=Path, default=None, metavar="FILE",
                        help="JSON, TOML or YAML file overriding configuration keys")
    parser.add_argument("--objects", nargs="+", default=None, metavar="OBJ",
                        help="classes of the study (default the paper's 20): any class `ycbgap objects` "
                             "lists, as keys (013_apple), bare names (apple) or numbers (13), separated "
                             "by spaces or commas; overrides the configuration file's objects")
    add_sensor_profile(parser)
    parser.add_argument("--seed", type=non_negative_int, default=None, help="master seed (0 is a seed)")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="parallel render processes; with --ray local, the CPUs of the local Ray instance")
    parser.add_argument("--ray", type=ray_address, default=None, metavar="ADDRESS",
                        help="run the scene bundles as Ray tasks (one CPU each): 'auto' (the cluster this "
                             "machine belongs to), an address such as ray://head:10001, or 'local' (start a "
                             "local instance); results as with --workers; a --sweep runs its studies side by "
                             "side there")
    parser.add_argument("--sweep", nargs="+", default=None, metavar="KEY=V1,V2",
                        help="sensitivity to the assumptions: run the study once as configured and once per "
                             "value of each KEY (a configuration key such as s2_pose, table_albedo, "
                             "tripod_distance_m, or sensor_params.<sensor>.<stage>.<param>; values JSON, "
                             "comma-separated outside brackets), each into OUT/<KEY>=<value>/; writes "
                             "OUT/sensitivity.md, sensitivity.json and a tornado chart")
    parser.add_argument("--save-models", action="store_true",
                        help="also save every model of Table I (each classifier on each feature set) "
                             "into OUT/models/<classifier>__<features>/ with OUT/models/index.json, "
                             "for ycbgap evaluate --models")
    parser.set_defaults(func=run)


def run(args) -> int:
    # The configuration is read and checked before the study's code (the renderer and the
    # recogniser, seconds) loads, so a bad file fails at once; `ycbgap --help` loads neither.
    from benchmarks import study  # lazy: a subcommand's code loads when it runs
    from benchmarks.study.markdown import pct  # lazy: as the line above

    objects = None if args.objects is None else \
        [n.strip() for arg in args.objects for n in arg.split(",") if n.strip()]
    try:
        config = study.load(args.config, quick_run=args.quick, ycb_root=args.ycb_root, seed=args.seed,
                            workers=args.workers, objects=objects)
    except TypeError as exc:  # a value of the wrong type in the file: one line, like the others
        raise ValueError(str(exc)) from None
    if args.sweep and args.save_models:
        raise ValueError("--save-models cannot be combined with --sweep (a sweep writes no models)")
    config = study_with_profile(config, args)
    if args.sweep:
        from benchmarks.study import sensitivity  # lazy: the study's code, once the configuration is checked

        document = sensitivity.run_sweep(config, sensitivity.parse_sweep(args.sweep), args.out, args.ycb_root,
                                         ray=args.ray)
        for key, (lo, hi) in sensitivity.ranges(document).items():
            print(f"{key}: gap {pct(lo)} to {pct(hi)} points (baseline {pct(document['baseline']['gap'])})")
        print(f"wrote {Path(args.out) / 'sensitivity.md'}")
        return 0
    results = study.run(config, args.ycb_root, ray=args.ray) if args.ray else study.run(config, args.ycb_root)
    doc = study.write(results, args.out, save_models=True) if args.save_models else study.write(results, args.out)
    h = results.headline
    fix = ("no fixes configured" if h["best_fix"] == "none" else
           f"best fix {h['best_fix']} recovers {pct(h['best_fix_recovered'])}% of it")
    print(f"scenario 1 {pct(h['scenario1'])}%, scenario 2 {pct(h['scenario2'])}%, "
          f"gap {pct(h['gap'])} points; {fix}")
    print(f"wrote {Path(args.out) / 'report.md'} and results.json in {doc['elapsed_s']:.0f} s")
    return 0
