"""The study's names and seeds: typed phase keys, derived seeds, fix columns and the effects
phase's scenes, shared by the planning, the sections and the analysis.

A :class:`Phase` names one group of jobs (``Phase("scenario2", "kinect_v1", 0)``); where a
phase is shown or written it renders as the slash-joined name the results have always used
(``"scenario2/kinect_v1/0"``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .calibration import CCM_TARGETS
from .config import StudyConfig
from .fixes import FIXES

#: Fixes whose visual features are extracted for training data: calibrations do not apply to
#: the rig, and the augmentation adds copies rather than a column.
TRAIN_FIXES = tuple(f for f in FIXES if not f.startswith("ccm_") and f != "augmentation")


class Phase(NamedTuple):
    """One phase of a study run: a section's jobs under one setting, at one learning seed.

    Attributes
    ----------
    section : str
        ``"scenario1"``, ``"scenario2"``, ``"effects"``, ``"shapley"``, ``"decomposition"`` or
        ``"multi"``.
    setting : str or None
        The sensor (scenario 2, multi-object scenes), the effect setting (effects:
        ``"none"``, ``"alone/<effect>"``, ``"all"``, ``"without/<effect>"``), the coalition
        (Shapley) or the chain's setting (decomposition); None for scenario 1.
    seed : int or None
        The learning seed's index (scenario 2, decomposition); None where the phase pools
        every seed.
    """

    section: str
    setting: str | None = None
    seed: int | None = None

    def __str__(self) -> str:
        """The phase's name as results have always shown it: its parts joined by ``/``."""
        return "/".join(str(part) for part in self if part is not None)


def derived_seed(config: StudyConfig, *keys: int) -> int:
    """A 31-bit seed for one part of the study, from the master seed and integer keys."""
    words = np.random.SeedSequence([config.seed, *keys]).generate_state(1, dtype=np.uint32)
    return int(words[0] >> 1)


def learning_seeds(config: StudyConfig) -> list[int]:
    """The learning seeds of a run: the master seed and the ``seeds - 1`` that follow it."""
    return [config.seed + s for s in range(config.seeds)]


def ccm_suffix(sensor: str, seed_index: int, target: str) -> str:
    """What follows ``@`` in the name of a calibration fitted for ``sensor`` at a seed onto the
    rig under the ``target`` light (:data:`benchmarks.study.calibration.CCM_TARGETS`)."""
    return f"{sensor}/{seed_index}/{target}"


def train_fixes(config: StudyConfig) -> tuple[str, ...]:
    """Fix columns extracted for training data (calibrations do not apply to the rig)."""
    return tuple(f for f in TRAIN_FIXES if f in config.fixes)


def test_fixes(config: StudyConfig, sensor: str, seed_index: int = 0) -> tuple[str, ...]:
    """Fix columns extracted for a test sensor's scenes at a seed (calibrations fitted for
    that sensor on that seed's calibration frame, one column per target light of
    :data:`benchmarks.study.calibration.CCM_TARGETS`); the columns are in the same order for
    every seed."""
    out = []
    for f in config.fixes:
        if f.startswith("ccm_"):
            out += [f"{f}@{ccm_suffix(sensor, seed_index, light)}" for light in CCM_TARGETS]
        elif f != "augmentation":
            out.append(f)
    return tuple(out)


def effect_views_per_seed(config: StudyConfig) -> int:
    """Views of each effects scene: ``effect_views`` per object shared out over the seeds'
    drops (rounded up), so that every seed brings its own scenes at about the same cost."""
    return -(-config.effect_views // config.seeds)


def effect_scenes(config: StudyConfig) -> list[tuple[str, int, int]]:
    """(object, scene seed, views) of every effects and Shapley job, seed-major: each seed's
    scenario-2 drop of each of the first ``effect_objects`` objects."""
    views = effect_views_per_seed(config)
    return [(k, derived_seed(config, 2, s, i), views)
            for s in range(config.seeds) for i, k in enumerate(config.objects[:config.effect_objects])]


def effect_settings(config: StudyConfig) -> dict[str, tuple[str, ...]]:
    """Sensor settings of the gap analysis: none (the rig), each effect alone, every effect
    (the Kinect) and, with ``config.leave_one_out``, every effect but one."""
    out = {"none": ()}
    for e in config.effects:
        out[f"alone/{e}"] = (e,)
    out["all"] = tuple(config.effects)
    for e in config.effects if config.leave_one_out else ():
        out[f"without/{e}"] = tuple(x for x in config.effects if x != e)
    return out


def per_seed(results: list[dict], config: StudyConfig) -> list[list[dict]]:
    """The results of an effects or Shapley phase (:func:`effect_scenes`' order, seed-major;
    classes left out of training removed from every seed alike) split by seed, for each
    learning seed to be tested on its own drops.

    Raises
    ------
    ValueError
        When the results do not split into ``config.seeds`` runs of the same objects.
    """
    n, rest = divmod(len(results), config.seeds)
    chunks = [results[s * n:(s + 1) * n] for s in range(config.seeds)]
    labels = [[str(np.asarray(r["label"])[0]) if len(r["label"]) else "" for r in c] for c in chunks]
    if rest or n == 0 or any(lab != labels[0] for lab in labels):
        raise ValueError(f"an effects phase must hold the same objects for each of the {config.seeds} seeds, "
                         f"got {len(results)} scenes")
    return chunks
