"""How the headline gap and its explanation move with the study's assumptions: a sweep.

Each assumption is a configuration key (the scene's: ``s2_pose``, ``table_albedo``,
``tripod_distance_m``, and ``background`` where the configuration has it; the sensors'
uncertain constants as ``sensor_params.<sensor>.<stage>.<param>``). :func:`run_sweep` runs
the study once as configured (the baseline) and once per value of each swept key, the
other keys as configured, and writes ``sensitivity.json``, ``sensitivity.md`` and a tornado
chart (``tornado.png``: per key, the range of the headline gap and of each decomposition
part over its values, against the baseline).

``ycbgap study --sweep KEY=V1,V2 ...`` is the entry point; values are JSON (``0.3``,
``"upright"`` or bare ``upright``, ``[0.6,1.0]``), separated by commas outside brackets.

The baseline and every value run side by side (:func:`benchmarks.study.pipeline.run_studies`),
on this machine's ``workers`` or on a Ray cluster (``ray``): their jobs run as one set of
scene bundles. Cost: a value that changes the scenario-2 scenes (pose, table, a Kinect
constant) also moves the in-scene ColorChecker, so the fitted fixes (calibration matrices,
the augmentation's span) change; their features are computed again from the cached views
(:func:`benchmarks.study.frames.cached_views`), so the turntable of scenario 1, whose pixels
such a value leaves alone, is rendered once for the whole sweep (about 22 minutes of the
full preset's). Only a value that changes the turntable's pixels (``background``) renders it
again.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from sim.serialize import atomic_write_bytes

from .config import StudyConfig
from .figures import save
from .headline import headline
from .output import write
from .pipeline import run_studies

#: Keys a sweep may not change: they say what is studied or how it runs, not an assumption.
NOT_SWEPT = ("objects", "quick", "workers", "bootstrap", "seed", "seeds", "s2_sensors", "classifiers")
PREFIX = "sensor_params."


def split_values(text: str) -> list[str]:
    """``text`` split at commas outside brackets and quotes: ``"[1,2],3"`` -> ``["[1,2]", "3"]``."""
    parts, depth, quoted, current = [], 0, False, ""
    for ch in text:
        if ch == '"':
            quoted = not quoted
        elif not quoted and ch in "[{":
            depth += 1
        elif not quoted and ch in "]}":
            depth -= 1
        if ch == "," and depth == 0 and not quoted:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    return [p.strip() for p in parts]


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text  # a bare word: a string


def parse_sweep(items: list[str]) -> dict[str, list]:
    """``["KEY=V1,V2", ...]`` as ``{KEY: [V1, V2]}``.

    Raises
    ------
    ValueError
        For an item without ``=``, no values, an empty value or a key given twice.
    """
    out: dict[str, list] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--sweep: expected KEY=V1,V2,..., got {item!r}")
        texts = split_values(values)
        if not values.strip() or any(not t for t in texts):
            raise ValueError(f"--sweep {key}: expected comma-separated values, got {values!r}")
        if key in out:
            raise ValueError(f"--sweep: key {key!r} given twice")
        out[key] = [_value(t) for t in texts]
    return out


def configure(config: StudyConfig, key: str, value) -> StudyConfig:
    """``config`` with ``key`` set to ``value`` (a field, or ``sensor_params.<sensor>.<stage>.<param>``),
    validated like any configuration; errors name the key and the value."""
    fields = {f.name for f in dataclasses.fields(StudyConfig)}
    if key.startswith(PREFIX):
        path = key[len(PREFIX):].split(".")
        if len(path) != 3 or not all(path):
            raise ValueError(f"--sweep {key}: expected sensor_params.<sensor>.<stage>.<param>")
        sensor, stage, param = path
        params = json.loads(json.dumps(config.sensor_params))  # a deep copy
        params.setdefault(sensor, {}).setdefault(stage, {})[param] = value
        changes = {"sensor_params": params}
    elif key in NOT_SWEPT:
        raise ValueError(f"--sweep {key}: {key} says what is studied or how it runs, not an assumption; "
                         f"sweepable keys: {sorted(fields - set(NOT_SWEPT))} and {PREFIX}<sensor>.<stage>.<param>")
    elif key not in fields:
        raise ValueError(f"--sweep {key}: unknown key; sweepable keys: {sorted(fields - set(NOT_SWEPT))} "
                         f"and {PREFIX}<sensor>.<stage>.<param>")
    else:
        changes = {key: tuple(value) if isinstance(value, list) else value}
    try:
        return dataclasses.replace(config, **changes)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"--sweep {key}={json.dumps(value)}: {exc}") from None


def check_sweep(config: StudyConfig, sweep: dict[str, list]) -> dict[str, list[StudyConfig]]:
    """Every swept configuration, built before any work so that a bad value fails first."""
    if not sweep:
        raise ValueError("--sweep: nothing to sweep")
    return {key: [configure(config, key, v) for v in values] for key, values in sweep.items()}


def summary(results: dict) -> dict:
    """The figures a sweep follows, from one study's ``results``: headline gap, scenario
    accuracies, the decomposition's parts and the Shapley values (where computed)."""
    h = headline(results)
    dec = results.get("decomposition") or {}
    shapley = results.get("shapley") or {}
    parts = dec.get("parts", {})
    parts = {k: parts[k] for k in dec.get("order", parts) if k in parts}  # the chain's order
    return {"scenario1": h["scenario1"], "scenario2": h["scenario2"], "gap": h["gap"],
            "parts": {k: p["difference"] for k, p in parts.items()},
            "shapley": {g: r["shapley"] for g, r in shapley.get("players", {}).items()},
            "ci95": {"parts": {k: p.get("ci95") for k, p in parts.items()},
                     "shapley": {g: r.get("ci95") for g, r in shapley.get("players", {}).items()}}}


def slug(key: str, value) -> str:
    """A folder name for one swept value."""
    text = json.dumps(value) if not isinstance(value, str) else value
    keep = "".join(c if c.isalnum() or c in "-_." else "_" for c in text)
    return f"{key}={keep}"


def run_sweep(config: StudyConfig, sweep: dict[str, list], out: str | Path, ycb_root=None,
              runner: Callable | None = None, progress: bool = True, ray: str | None = None) -> dict:
    """Run the baseline and every swept value, each into its own folder under ``out``; write
    ``sensitivity.json``, ``sensitivity.md`` and ``tornado.png``; return the document.

    By default the studies run side by side (:func:`benchmarks.study.pipeline.run_studies`,
    on the Ray cluster at ``ray`` when given) and each is written with
    :func:`benchmarks.study.write`; a ``runner(config, out, root)`` returning the document of
    results.json runs them one after another instead."""
    configs = check_sweep(config, sweep)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    folders = [("baseline", config)] + [(slug(key, value), swept) for key, values in sweep.items()
                                        for value, swept in zip(values, configs[key], strict=True)]
    if runner is None:
        studies = run_studies([c for _, c in folders], ycb_root, progress=progress, ray=ray)
        docs = {folder: write(results, out / folder) for (folder, _), results in zip(folders, studies, strict=True)}
    else:
        docs = {folder: runner(c, out / folder, ycb_root) for folder, c in folders}
    base = summary(docs["baseline"]["results"])
    rows: dict[str, list] = {}
    for key, values in sweep.items():
        rows[key] = [{"value": value, "folder": slug(key, value), **summary(docs[slug(key, value)]["results"])}
                     for value in values]
    document = {"baseline": base, "sweep": rows, "config": config.to_dict()}
    document["tornado"] = tornado_chart(document, out / "tornado.png")
    atomic_write_bytes(out / "sensitivity.json",
                       (json.dumps(document, indent=2, sort_keys=True, allow_nan=True) + "\n").encode())
    atomic_write_bytes(out / "sensitivity.md", report(document).encode())
    return document


def ranges(document: dict, quantity: str = "gap") -> dict[str, tuple[float, float]]:
    """Per swept key, the lowest and highest value of ``quantity`` (``gap`` or a part
    ``parts.sensor``, or a Shapley group ``shapley.exposure``) over its values."""
    def get(row):
        if "." not in quantity:
            return row[quantity]
        section, name = quantity.split(".", 1)
        return row[section].get(name, float("nan"))

    return {key: (min(get(r) for r in rows), max(get(r) for r in rows)) for key, rows in document["sweep"].items()}


def report(document: dict) -> str:
    """``sensitivity.md``: the baseline, then each key's values with the gap, its parts and
    the Shapley values."""
    def pct(x):
        return "n/a" if x is None or x != x else f"{100 * x:.1f}"

    def with_ci(r, section, name):
        ci = r.get("ci95", {}).get(section, {}).get(name)
        value = pct(r[section].get(name))
        return value if ci is None or value == "n/a" else f"{value} [{pct(ci[0])}, {pct(ci[1])}]"

    base = document["baseline"]
    parts = list(base["parts"])
    groups = list(base["shapley"])
    head = ["key", "value", "scenario 1", "scenario 2", "gap", *parts, *(f"Shapley {g}" for g in groups)]
    lines = ["# Sensitivity of the gap to the study's assumptions", "",
             "Each row runs the study with one key changed, every other key as in the baseline. "
             "Figures in points of accuracy; brackets: 95% intervals of that run (the decomposition's "
             "over objects, the Shapley values' over scenes). Rows are separate runs, so the "
             "difference between two rows carries no paired interval: read a change smaller than "
             "the intervals' half-widths as not shown.", "", f"![tornado]({document['tornado']})", "",
             "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]

    def row(key, value, r):
        cells = [key, value, pct(r["scenario1"]), pct(r["scenario2"]), pct(r["gap"]),
                 *(with_ci(r, "parts", p) for p in parts), *(with_ci(r, "shapley", g) for g in groups)]
        return "| " + " | ".join(str(c) for c in cells) + " |"

    lines.append(row("(baseline)", "", base))
    for key, rows in document["sweep"].items():
        lines += [row(key, json.dumps(r["value"]), r) for r in rows]
    return "\n".join(lines) + "\n"


def tornado_chart(document: dict, path: Path) -> str:
    """Per swept key, the span of the headline gap over its values and the baseline (a bar,
    widest on top; a dot and a label per value), and beside it the same for the sensor part
    where the studies decomposed the gap."""
    base = document["baseline"]
    panels = [("gap", "headline gap", base["gap"])]
    if "sensor" in base.get("parts", {}):
        panels.append(("parts.sensor", "sensor part", base["parts"]["sensor"]))

    def width(k):
        lo, hi = ranges(document, "gap")[k]
        return max(hi, base["gap"]) - min(lo, base["gap"])

    keys = sorted(document["sweep"], key=lambda k: -width(k))
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels) + 2.5, 0.6 * len(keys) + 1.8),
                             squeeze=False, sharey=True)
    for column, (ax, (quantity, title, centre)) in enumerate(zip(axes[0], panels, strict=True)):
        y = np.arange(len(keys))
        every = [100 * centre]
        for i, k in enumerate(keys):
            section, _, name = quantity.partition(".")
            values = [100 * (r[quantity] if not name else r[section].get(name, float("nan")))
                      for r in document["sweep"][k]]
            lo, hi = min(values + [100 * centre]), max(values + [100 * centre])
            ax.barh(i, max(hi - lo, 0.4), left=lo if hi > lo else lo - 0.2, color="tab:blue", alpha=0.35)
            for r, v in zip(document["sweep"][k], values, strict=True):
                ax.plot(v, i, "o", color="tab:blue", ms=4)
                ax.annotate(json_value(r["value"]), (v, i), xytext=(0, 6), textcoords="offset points",
                            ha="center", fontsize=7)
            every += values
        finite = [v for v in every if v == v]
        pad = max(2.0, 0.1 * (max(finite) - min(finite)))
        ax.set_xlim(min(finite) - pad, max(finite) + pad)
        ax.axvline(100 * centre, color="black", lw=1)
        if column == 0:  # the panels share their rows: one set of labels
            ax.set_yticks(y, [tornado_label(k) for k in keys])
        ax.set_ylim(len(keys) - 0.4, -0.8)
        ax.set_xlabel(f"{title} (points; black line: the baseline)")
        ax.set_title(f"{title} over each assumption's values")
    fig.tight_layout()
    return save(fig, path)


def tornado_label(key: str) -> str:
    """A swept key as a row label: ``sensor_params.kinect_v1.exposure.centre_sigma`` ->
    ``kinect_v1 exposure.centre_sigma``; scene keys as they are."""
    if key.startswith("sensor_params."):
        sensor, _, rest = key.removeprefix("sensor_params.").partition(".")
        return f"{sensor} {rest}"
    return key


def json_value(value) -> str:
    """A swept value as its label: a string as it is, anything else as JSON."""
    return value if isinstance(value, str) else json.dumps(value)
