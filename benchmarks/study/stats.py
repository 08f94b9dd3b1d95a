"""Accuracy with uncertainty: cluster-bootstrap intervals (the resampled unit, a scene or an
object, named explicitly), paired differences and shares, many settings compared with one
(Holm's adjustment), the difference a run can detect, the spread over seeds."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.stats


def accuracy(y_true: np.ndarray, y_pred: np.ndarray) -> float:
    """Share of correct predictions, in [0, 1]; NaN for no samples."""
    y_true, y_pred = np.asarray(y_true), np.asarray(y_pred)
    if y_true.shape != y_pred.shape:
        raise ValueError(f"y_true and y_pred must have one shape, got {y_true.shape} and {y_pred.shape}")
    return float(np.mean(y_true == y_pred)) if y_true.size else float("nan")


def bootstrap_ci(y_true: np.ndarray, y_pred: np.ndarray, rng: np.random.Generator,
                 resamples: int = 1000, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the accuracy, resampling test samples.

    Parameters
    ----------
    y_true, y_pred : (n,) arrays
        Labels and predictions of the same test samples.
    rng : numpy.random.Generator
        Source of the resampling indices.
    resamples : int
        Number of bootstrap resamples.
    level : float
        Coverage of the interval, in (0, 1).
    """
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    correct = (np.asarray(y_true) == np.asarray(y_pred)).astype(float)
    if correct.size == 0:
        return (float("nan"), float("nan"))
    idx = rng.integers(0, correct.size, size=(resamples, correct.size))
    means = correct[idx].mean(axis=1)
    tail = (1 - level) / 2 * 100
    lo, hi = np.percentile(means, [tail, 100 - tail])
    return float(lo), float(hi)


def seed_spread(values: list[float]) -> dict[str, float]:
    """Mean, standard deviation, min and max of one accuracy over several seeds."""
    arr = np.asarray(values, dtype=float)
    return {"mean": float(arr.mean()), "std": float(arr.std(ddof=1)) if arr.size > 1 else 0.0,
            "min": float(arr.min()), "max": float(arr.max()), "seeds": int(arr.size)}


def gap_recovered(s1: float, s2_base: float, s2_fixed: float) -> float:
    """Share of the scenario-1 to scenario-2 gap a fix wins back: (fixed - base) / (s1 - base).

    NaN when there is no gap to recover.
    """
    gap = s1 - s2_base
    return float((s2_fixed - s2_base) / gap) if gap > 1e-12 else float("nan")


# --- cluster bootstrap --------------------------------------------------------------------

@dataclass(frozen=True)
class Interval:
    """A point estimate with a bootstrap interval over clusters.

    Attributes
    ----------
    estimate : float
        The statistic on the data as observed.
    low, high : float
        Interval bounds (NaN when there are fewer than two clusters).
    se : float
        Bootstrap standard error (standard deviation of the resampled statistic).
    level : float
        Coverage of the interval.
    unit : str
        What was resampled ("scene", "object", "view", ...).
    clusters : int
        Number of clusters resampled.
    """

    estimate: float
    low: float
    high: float
    se: float
    level: float
    unit: str
    clusters: int

    def to_dict(self) -> dict:
        """JSON-ready: ``{"estimate", "ci95" | "ci<level>", "se", "unit", "clusters"}``."""
        return {"estimate": self.estimate, f"ci{round(100 * self.level)}": [self.low, self.high],
                "se": self.se, "unit": self.unit, "clusters": self.clusters}


def _cluster_totals(values: np.ndarray, clusters) -> tuple[np.ndarray, np.ndarray]:
    """Per-cluster column sums (k, j) and sample counts (k,)."""
    clusters = np.asarray(clusters)
    if clusters.shape != values.shape[:1]:
        raise ValueError(f"clusters must give one label per sample ({values.shape[0]}), "
                         f"got shape {clusters.shape}")
    _, inverse = np.unique(clusters, return_inverse=True)
    k = int(inverse.max()) + 1 if inverse.size else 0
    totals = np.stack([np.bincount(inverse, weights=values[:, c], minlength=k)
                       for c in range(values.shape[1])], axis=1)
    return totals, np.bincount(inverse, minlength=k).astype(float)


def cluster_bootstrap(values, clusters, statistic=None, *, rng: np.random.Generator,
                      resamples: int = 1000, level: float = 0.95, unit: str = "scene",
                      method: str = "percentile") -> Interval:
    """Bootstrap interval of a statistic of per-sample means, resampling whole clusters.

    Views of one scene are correlated (same pose, light and segmentation), so resampling
    views understates the uncertainty by the design effect 1 + (m - 1) ICC (m views per
    scene, ICC the intra-scene correlation). Here the unit of resampling is explicit: every
    sample carries its cluster label (its scene, or its object) and clusters are drawn with
    replacement, each bringing all of its samples, in every column at once (paired).

    Computed with :func:`scipy.stats.bootstrap` over the per-cluster totals (paired), the
    statistic a ratio of resampled sums, so clusters of unequal size weigh by their size.

    Parameters
    ----------
    values : (n,) or (n, j) float
        Per-sample values (e.g. 1.0 for a correct prediction), j conditions on the same
        samples (paired).
    clusters : (n,) hashable
        Cluster label of each sample.
    statistic : callable, optional
        Maps the (..., j) column means to (...) (vectorised); default: the first column's
        mean. E.g. ``lambda m: m[..., 1] - m[..., 0]`` for a paired difference.
    rng : numpy.random.Generator
    resamples : int
    level : float in (0, 1)
    unit : str
        Name of what a cluster is (recorded in the result).
    method : "percentile", "basic" or "BCa" (scipy's names).

    Returns
    -------
    Interval
        NaN bounds with fewer than two clusters (nothing to resample).
    """
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if int(resamples) < 2:
        raise ValueError(f"resamples must be at least 2, got {resamples}")
    values = np.asarray(values, dtype=np.float64)
    values = values[:, None] if values.ndim == 1 else values
    if values.ndim != 2:
        raise ValueError(f"values must be (n,) or (n, j), got shape {values.shape}")
    statistic = statistic or (lambda m: m[..., 0])
    if values.shape[0] == 0:
        return Interval(float("nan"), float("nan"), float("nan"), float("nan"), level, unit, 0)
    totals, counts = _cluster_totals(values, clusters)
    estimate = float(statistic(totals.sum(0) / counts.sum()))
    if len(counts) < 2:
        return Interval(estimate, float("nan"), float("nan"), float("nan"), level, unit, len(counts))

    def stat(*arrays, axis=-1):  # arrays: each column's cluster totals, then the counts
        means = np.stack([a.sum(axis) for a in arrays[:-1]], axis=-1) / arrays[-1].sum(axis)[..., None]
        return statistic(means)

    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.stats.DegenerateDataWarning)  # NaN replicates: below
        res = scipy.stats.bootstrap((*totals.T, counts), stat, n_resamples=int(resamples), paired=True,
                                    vectorized=True, confidence_level=level, method=method, rng=rng)
    dist = res.bootstrap_distribution
    finite = dist[np.isfinite(dist)]
    se = float(np.std(finite, ddof=1)) if finite.size > 1 else float("nan")
    low, high = res.confidence_interval
    if method == "percentile" and 0 < finite.size < dist.size:
        # A ratio is undefined in some replicates (no gap left to recover there): the
        # percentiles of the defined ones, as scipy's quantile would give NaN.
        tail = (1 - level) / 2 * 100
        low, high = np.percentile(finite, [tail, 100 - tail])
    return Interval(estimate, float(low), float(high), se, level, unit, len(counts))


def paired_difference(a, b, clusters, **kwargs) -> Interval:
    """mean(b) - mean(a) over the same samples (e.g. the cost of an effect: a = with it,
    b = without), with a cluster-bootstrap interval (keywords of :func:`cluster_bootstrap`)."""
    return cluster_bootstrap(np.c_[np.asarray(a, float), np.asarray(b, float)], clusters,
                             lambda m: m[..., 1] - m[..., 0], **kwargs)


def paired_ratio(part_a, part_b, whole_a, whole_b, clusters, **kwargs) -> Interval:
    """A share of a difference: (mean(part_b) - mean(part_a)) / (mean(whole_b) - mean(whole_a)),
    all four on the same samples and resampled together (e.g. the share of the gap one effect
    explains, or the share a fix recovers); NaN where the whole difference vanishes."""
    cols = np.c_[tuple(np.asarray(x, float) for x in (part_a, part_b, whole_a, whole_b))]

    def share(m):
        whole = m[..., 3] - m[..., 2]
        return np.where(np.abs(whole) > 1e-12, (m[..., 1] - m[..., 0]) / np.where(whole == 0, 1, whole),
                        np.nan)

    return cluster_bootstrap(cols, clusters, share, **kwargs)


def recovery(base, fixed, clusters, reference: float, **kwargs) -> Interval:
    """Share of the gap a fix recovers, (mean(fixed) - mean(base)) / (reference - mean(base)),
    resampling clusters of the paired scenario-2 samples; ``reference`` (the scenario-1
    accuracy) is held fixed, so the interval covers the test scenes' uncertainty only."""
    cols = np.c_[np.asarray(base, float), np.asarray(fixed, float)]

    def share(m):
        gap = reference - m[..., 0]
        return np.where(gap > 1e-12, (m[..., 1] - m[..., 0]) / np.where(gap > 1e-12, gap, 1.0), np.nan)

    return cluster_bootstrap(cols, clusters, share, **kwargs)


def holm(p_values) -> np.ndarray:
    """Holm's step-down adjustment of ``p_values`` (m,) for comparing m things at once (Holm
    1979): the k-th smallest p times (m - k + 1), made non-decreasing in that order and capped
    at 1; reject where the adjusted p is below the level. NaN p-values are left out of m and
    stay NaN. Returns (m,) float in the order given."""
    # A few lines here: scipy has no Holm adjustment, and statsmodels is not a dependency.
    p = np.asarray(p_values, dtype=float)
    if p.ndim != 1:
        raise ValueError(f"p_values must be (m,), got shape {p.shape}")
    out = np.full(p.shape, np.nan)
    finite = np.flatnonzero(np.isfinite(p))
    order = finite[np.argsort(p[finite], kind="stable")]
    scaled = p[order] * (len(order) - np.arange(len(order)))
    out[order] = np.minimum(1.0, np.maximum.accumulate(scaled))
    return out


@dataclass(frozen=True)
class Comparisons:
    """Every column of paired samples against one reference column, on the same resampled
    clusters (:func:`paired_comparisons`).

    Attributes
    ----------
    difference : (j,) float
        mean(column) - mean(reference) (0 for the reference itself).
    low, high : (j,) float
        Percentile bootstrap interval of each difference (unadjusted).
    p : (j,) float
        Two-sided bootstrap p-value of each difference (NaN for the reference).
    p_holm : (j,) float
        ``p`` adjusted with :func:`holm` over the j - 1 comparisons.
    level : float
        Coverage of the intervals; a difference is resolved where ``p_holm < 1 - level``.
    unit : str
        What was resampled.
    clusters : int
        Number of clusters resampled.
    resamples : int
        Bootstrap resamples (the smallest p-value they give is 2 / (resamples + 1)).
    """

    difference: np.ndarray
    low: np.ndarray
    high: np.ndarray
    p: np.ndarray
    p_holm: np.ndarray
    level: float
    unit: str
    clusters: int
    resamples: int

    @property
    def resolved(self) -> np.ndarray:
        """(j,) bool: differences that stay significant after Holm's adjustment."""
        return np.nan_to_num(self.p_holm, nan=1.0) < 1 - self.level


def paired_comparisons(values, clusters, reference: int, *, rng: np.random.Generator, resamples: int = 1000,
                       level: float = 0.95, unit: str = "scene") -> Comparisons:
    """Each column of ``values`` against column ``reference`` by a paired cluster bootstrap:
    one set of resampled clusters for every column (each comparison sees the same scenes in
    both of its settings, and all comparisons the same resamples), the difference of the
    pooled means as in :func:`cluster_bootstrap` (clusters weigh by their size).

    The p-value of a difference is twice the smaller share of resampled differences on either
    side of zero, each counted with one added to numerator and denominator (the smallest
    level at which the percentile interval excludes zero; Davison and Hinkley 1997, Sec. 4.4),
    capped at 1; the p-values are adjusted with :func:`holm` over the comparisons.

    Parameters
    ----------
    values : (n, j) float
        Per-sample values (1.0 for a correct prediction) of j settings on the same samples.
    clusters : (n,) hashable
        Cluster label of each sample.
    reference : int
        Column every other is compared with.
    rng : numpy.random.Generator
    resamples : int
    level : float in (0, 1)
    unit : str
    """
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if int(resamples) < 2:
        raise ValueError(f"resamples must be at least 2, got {resamples}")
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or not 0 <= reference < values.shape[1]:
        raise ValueError(f"values must be (n, j) with reference in [0, j), got shape {values.shape} "
                         f"and reference {reference}")
    j = values.shape[1]
    nan = np.full(j, np.nan)
    if values.shape[0] == 0:
        return Comparisons(nan, nan, nan, nan, nan, level, unit, 0, int(resamples))
    totals, counts = _cluster_totals(values, clusters)
    means = totals.sum(0) / counts.sum()
    difference = means - means[reference]
    k = len(counts)
    if k < 2:
        return Comparisons(difference, nan, nan, nan, nan, level, unit, k, int(resamples))
    draws = rng.integers(0, k, size=(int(resamples), k))
    boot = totals[draws].sum(1) / counts[draws].sum(1)[:, None]  # (resamples, j)
    d = boot - boot[:, [reference]]
    tail = (1 - level) / 2 * 100
    low, high = np.percentile(d, [tail, 100 - tail], axis=0)
    below, above = (d <= 0).sum(0), (d >= 0).sum(0)
    p = np.minimum(1.0, 2 * (np.minimum(below, above) + 1) / (int(resamples) + 1))
    p[reference] = np.nan
    return Comparisons(difference, low, high, p, holm(p), level, unit, k, int(resamples))


def cluster_split(clusters, strata, rng: np.random.Generator, share: float = 0.5) -> np.ndarray:
    """(n,) bool: samples of a random ``share`` of the clusters (True), drawn within each
    stratum (e.g. the object a scene shows) so both parts keep every stratum with at least
    two clusters; for choosing on one part (validation scenes) and scoring on the other.

    Parameters
    ----------
    clusters, strata : (n,) hashable
        Cluster of each sample and the stratum of its cluster (one per cluster).
    """
    if not 0 < share < 1:
        raise ValueError(f"share must be in (0, 1), got {share}")
    clusters, strata = np.asarray(clusters), np.asarray(strata)
    if clusters.shape != strata.shape:
        raise ValueError(f"clusters and strata must have one shape, got {clusters.shape} and {strata.shape}")
    names, first = np.unique(clusters, return_index=True)
    chosen = []
    for stratum in np.unique(strata[first]):
        members = names[strata[first] == stratum]
        k = int(round(share * len(members))) if len(members) > 1 else int(rng.random() < share)
        chosen += list(rng.permutation(members)[:k])
    return np.isin(clusters, chosen)


def minimum_detectable_difference(interval: Interval, power: float = 0.8) -> float:
    """The smallest true difference a test at the interval's level would detect with
    probability ``power``: (z_(1 - alpha/2) + z_power) * SE, the SE read from the interval's
    width (width / (2 z_(1 - alpha/2))), so it carries the clustering.

    Apply it to the interval of a paired difference (the SE of the quantity compared). The
    default power of 0.8 is the usual convention (Cohen 1988), not a property of the data.
    """
    if not 0 < power < 1:
        raise ValueError(f"power must be in (0, 1), got {power}")
    z_alpha = scipy.stats.norm.ppf(0.5 + interval.level / 2)
    se = (interval.high - interval.low) / (2 * z_alpha)
    return float((z_alpha + scipy.stats.norm.ppf(power)) * se)


def design_effect(values, clusters) -> dict[str, float]:
    """Intra-cluster correlation (one-way ANOVA estimator) and the design effect
    1 + (m - 1) ICC, with m the mean cluster size (Kish 1965). NaN when the clusters hold
    fewer than two samples on average (the estimator is then unstable, even far below its
    floor of -1 / (m - 1)).

    Returns
    -------
    dict with "icc", "design_effect", "mean_cluster_size", "clusters".
    """
    values = np.asarray(values, dtype=np.float64)
    totals, counts = _cluster_totals(values[:, None], clusters)
    k, n = len(counts), counts.sum()
    if k < 2 or n < 2 * k:
        return {"icc": float("nan"), "design_effect": float("nan"),
                "mean_cluster_size": float(n / max(k, 1)), "clusters": int(k)}
    means = totals[:, 0] / counts
    _, inverse = np.unique(np.asarray(clusters), return_inverse=True)
    grand = values.mean()
    msb = float((counts * (means - grand) ** 2).sum() / (k - 1))
    msw = float(((values - means[inverse]) ** 2).sum() / (n - k))
    m0 = (n - (counts**2).sum() / n) / (k - 1)  # effective cluster size (unequal clusters)
    icc = (msb - msw) / (msb + (m0 - 1) * msw) if msb + (m0 - 1) * msw > 0 else float("nan")
    m = n / k
    return {"icc": float(icc), "design_effect": float(1 + (m - 1) * icc),
            "mean_cluster_size": float(m), "clusters": int(k)}
