"""``ycbgap bench TARGET``: performance benchmarks that print ratios against a baseline
measured in the same run (never timed tests).

Each target module exposes ``register(subparsers)`` like a subcommand; add it to ``TARGETS``.
"""

from __future__ import annotations

import importlib

TARGETS = ("benchmarks.bench.sim", "benchmarks.bench.render", "benchmarks.bench.recognition",
           "benchmarks.bench.dataset", "benchmarks.bench.sensorise")


def register(subparsers) -> None:
    """Add ``bench`` and one sub-subcommand per benchmark target."""
    parser = subparsers.add_parser(
        "bench", help="performance benchmarks (medians of several runs, with baselines)"
    )
    targets = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    for name in TARGETS:
        importlib.import_module(name).register(targets)
