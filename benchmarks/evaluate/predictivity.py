"""How well the simulated side ranks and predicts models: the numbers over a set of models.

For every model the simulated accuracy ``S`` and the real accuracy ``R`` (the share of the
scored objects recognised, :func:`benchmarks.evaluate.score.scored`). Over the models:

- Pearson's r and Spearman's rho between S and R (``scipy.stats``);
- MMRV, the mean maximum rank violation of SIMPLER (Li et al. 2024, docs/references.md):
  ``MMRV = (1/N) sum_i max_j |R_i - R_j| 1[(S_i < S_j) != (R_i < R_j)]``, the mean over the
  models of the largest real-accuracy gap to a model the simulation orders the other way
  (0 when the simulation ranks every pair as reality does; in accuracy units).

Each comes with a bootstrap interval over the real set's scenes (videos): a replicate draws
scenes with replacement and recomputes every model's accuracies from the drawn scenes.
With twins (:mod:`benchmarks.evaluate.twins`) the simulated side has the real side's scenes
and the same draw serves both (paired); otherwise the simulated scenes are drawn apart.
A replicate where a statistic is undefined (every model at one accuracy: no correlation)
is left out and the number kept is recorded.

:func:`paired_objects` pairs real and twin records by (frame, ground-truth index), and
:func:`paired_differences` gives real minus twin per object with a cluster interval over
scenes (:func:`benchmarks.study.stats.paired_difference`).
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.stats

from benchmarks.study.stats import cluster_bootstrap, paired_difference

from .score import MISSED, ObjectRecord, _low_visibility, scored

#: Bootstrap settings of this module's intervals.
RESAMPLES, LEVEL = 2000, 0.95


def mmrv(real, sim) -> float:
    """Mean maximum rank violation of accuracies ``real`` and ``sim`` (N,) of N models (module
    notes); 0.0 for a single model."""
    R, S = np.asarray(real, float), np.asarray(sim, float)
    if R.shape != S.shape or R.ndim != 1:
        raise ValueError(f"real and sim must be two (N,) arrays, got {R.shape} and {S.shape}")
    if not len(R):
        raise ValueError("mmrv needs at least one model, got 0")
    violated = (S[:, None] < S[None, :]) != (R[:, None] < R[None, :])
    return float((np.abs(R[:, None] - R[None, :]) * violated).max(axis=1).mean())


def _correlation(fn, real, sim) -> float | None:
    R, S = np.asarray(real, float), np.asarray(sim, float)
    if len(R) < 2 or np.ptp(R) == 0 or np.ptp(S) == 0:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        value = float(fn(S, R)[0])
    return None if np.isnan(value) else value


def rank_statistics(real, sim) -> dict:
    """``pearson_r``, ``spearman_rho`` (None where undefined: fewer than two models, or one
    side constant) and ``mmrv`` of per-model accuracies."""
    return {"pearson_r": _correlation(scipy.stats.pearsonr, real, sim),
            "spearman_rho": _correlation(scipy.stats.spearmanr, real, sim),
            "mmrv": mmrv(real, sim)}


def scene_totals(records_by_model: list[list[ObjectRecord]], classes, scenes: list[str]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(M, C) correct counts and (M, C) scored-object counts of each model in each of
    ``scenes`` (records of another scene are an error)."""
    index = {s: i for i, s in enumerate(scenes)}
    sums = np.zeros((len(records_by_model), len(scenes)))
    counts = np.zeros_like(sums)
    for m, records in enumerate(records_by_model):
        for r in scored(records, classes):
            sums[m, index[r.cluster]] += r.pred == r.true
            counts[m, index[r.cluster]] += 1
    return sums, counts


def _accuracies(sums: np.ndarray, counts: np.ndarray, pick: np.ndarray) -> np.ndarray:
    """(B, M) accuracies of the (B, C) scene draws ``pick`` (NaN where a draw holds no
    scored object)."""
    total = counts[:, pick].sum(-1).T
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, sums[:, pick].sum(-1).T / np.maximum(total, 1), np.nan)


def _interval(values: list[float | None]) -> dict:
    finite = np.array([v for v in values if v is not None and np.isfinite(v)], float)
    if finite.size < 2:
        return {"interval": [None, None], "replicates": int(finite.size)}
    tail = (1 - LEVEL) / 2 * 100
    lo, hi = np.percentile(finite, [tail, 100 - tail])
    return {"interval": [float(lo), float(hi)], "replicates": int(finite.size)}


def predictivity(real: list[list[ObjectRecord]], sim: list[list[ObjectRecord]], classes,
                 paired: bool, seed: int = 0, resamples: int = RESAMPLES) -> dict:
    """Pearson r, Spearman rho and MMRV of the models' simulated against real accuracy, each
    with its scene-bootstrap interval (module notes).

    Parameters
    ----------
    real, sim : list over the M models of their ObjectRecords on each side
    classes : the models' classes (a set's models share them)
    paired : bool
        The simulated side has the real side's scenes (twins): one draw for both.
    seed, resamples : the bootstrap's
    """
    if len(real) != len(sim) or not real:
        raise ValueError(f"real and sim must hold the same models, got {len(real)} and {len(sim)}")
    rng = np.random.default_rng(seed)
    real_scenes = sorted({r.cluster for rs in real for r in rs})
    sim_scenes = sorted({r.cluster for rs in sim for r in rs})
    if paired:  # one scene index for both sides
        real_scenes = sim_scenes = sorted(set(real_scenes) | set(sim_scenes))
    r_sums, r_counts = scene_totals(real, classes, real_scenes)
    s_sums, s_counts = scene_totals(sim, classes, sim_scenes)
    R = r_sums.sum(1) / np.maximum(r_counts.sum(1), 1)
    S = s_sums.sum(1) / np.maximum(s_counts.sum(1), 1)
    out = {"models": len(real), "real": R.tolist(), "sim": S.tolist(), **rank_statistics(R, S)}
    pick_r = rng.integers(0, len(real_scenes), size=(resamples, len(real_scenes)))
    pick_s = pick_r if paired else rng.integers(0, len(sim_scenes), size=(resamples, len(sim_scenes)))
    Rb, Sb = _accuracies(r_sums, r_counts, pick_r), _accuracies(s_sums, s_counts, pick_s)
    draws = [rank_statistics(r, s) if np.isfinite(r).all() and np.isfinite(s).all() else {}
             for r, s in zip(Rb, Sb, strict=True)]
    few = min(len(real_scenes), len(sim_scenes)) < 2
    for key in ("pearson_r", "spearman_rho", "mmrv"):
        iv = _interval([d.get(key) for d in draws])
        out[f"{key}_interval"] = [None, None] if few else iv["interval"]
        out[f"{key}_replicates"] = 0 if few else iv["replicates"]
    out["bootstrap"] = {"unit": "scene", "paired": bool(paired), "resamples": int(resamples),
                        "seed": int(seed), "level": LEVEL, "real_scenes": len(real_scenes),
                        "sim_scenes": len(sim_scenes)}
    return out


def paired_objects(real: list[ObjectRecord], twin: list[ObjectRecord], classes
                   ) -> list[tuple[ObjectRecord, ObjectRecord]]:
    """(real, twin) record pairs of one model: the same frame and ground-truth index, of the
    model's classes and scored on both sides (visible enough in each)."""
    known = {str(c) for c in classes}
    twins = {(r.frame, r.gt): r for r in twin}
    pairs = []
    for r in real:
        t = twins.get((r.frame, r.gt))
        if (t is not None and r.true in known and t.true == r.true
                and not _low_visibility(r) and not _low_visibility(t)):
            pairs.append((r, t))
    return pairs


def _bounds(iv) -> list:
    return [None if np.isnan(v) else float(v) for v in (iv.low, iv.high)]


def paired_differences(real: list[ObjectRecord], twin: list[ObjectRecord], classes,
                       seed: int = 0) -> dict:
    """Real minus twin over the paired objects (:func:`paired_objects`): accuracy, IoU and
    the missed share, each with a scene-cluster interval; and the pairs themselves."""
    pairs = paired_objects(real, twin, classes)
    rng = np.random.default_rng(seed)
    clusters = np.array([r.cluster for r, _ in pairs])
    out = {"objects": len(pairs), "clusters": len(set(clusters.tolist())),
           "unit": "scene", "seed": int(seed), "resamples": RESAMPLES}
    measures = {"accuracy": lambda r: float(r.pred == r.true), "iou": lambda r: r.iou,
                "missed": lambda r: float(r.pred == MISSED)}
    for key, value in measures.items():
        if not pairs:
            out[key] = {"real_minus_twin": None, "interval": [None, None]}
            continue
        a = [value(t) for _, t in pairs]
        b = [value(r) for r, _ in pairs]
        iv = paired_difference(a, b, clusters, rng=rng, resamples=RESAMPLES, unit="scene")
        out[key] = {"real_minus_twin": iv.estimate, "interval": _bounds(iv),
                    "real": float(np.mean(b)), "twin": float(np.mean(a))}
    out["pairs"] = [{"frame": r.frame, "gt": r.gt, "class": r.true, "real": r.pred,
                     "twin": t.pred, "real_iou": r.iou, "twin_iou": t.iou} for r, t in pairs]
    return out


def accuracy_interval(records: list[ObjectRecord], classes, seed: int = 0) -> dict:
    """Accuracy over the scored records with its scene-cluster interval."""
    inside = scored(records, classes)
    if not inside:
        return {"accuracy": None, "interval": [None, None], "objects": 0, "clusters": 0}
    iv = cluster_bootstrap([float(r.pred == r.true) for r in inside], [r.cluster for r in inside],
                           rng=np.random.default_rng(seed), resamples=RESAMPLES, unit="scene")
    return {"accuracy": iv.estimate, "interval": _bounds(iv), "objects": len(inside),
            "clusters": iv.clusters}


def interval_text(interval, signed: bool = False, single: str = "[one scene: no interval]") -> str:
    """``[lo, hi]`` of a (low, high) share interval in percent, one decimal (``signed``: with
    a sign, for differences); ``single`` when it has none (one scene)."""
    lo, hi = interval
    if lo is None:
        return single
    fmt = "{:+.1f}" if signed else "{:.1f}"
    return f"[{fmt.format(100 * lo)}, {fmt.format(100 * hi)}]"

