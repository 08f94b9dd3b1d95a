"""What a section of the study is: its jobs, its analysis, its part of the report and its
figures (:data:`benchmarks.study.sections.SECTIONS` lists them), and what its analysis sees."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import StudyConfig
from .evaluate import Outcome, Samples
from .frames import Job
from .keys import Phase


@dataclass
class Context:
    """What every section's analysis sees, built once per run by
    :func:`benchmarks.study.analysis.analyse`.

    Attributes
    ----------
    config : StudyConfig
        The run's configuration.
    results : dict of Phase to list of dict
        Every phase's job results, classes that cannot be trained on left out.
    train : Samples
        The scenario-1 training samples of the trainable classes (no fix column).
    net : str
        The main classifier (the network where the study has it).
    rng : numpy.random.Generator
        The analysis' one random stream, drawn from by the sections in registry order (so a
        section appended to the registry leaves every other section's numbers as they were).
    progress : callable or None
        ``progress(description, total)`` makes a progress bar (or None: none).
    outcomes : dict of str to Outcome
        Outcomes one section hands to a later one (``"scenario1"`` and ``"scenario2"``: the
        main classifier's Table I outcomes; ``"rig_lab"`` and ``"rig_studio"``: the
        decomposition's rig on scenario 2's drops under the lab's light and the studio's).
    """

    config: StudyConfig
    results: dict[Phase, list[dict]]
    train: Samples
    net: str
    rng: np.random.Generator
    progress: Callable | None = None
    outcomes: dict[str, Outcome | None] = field(default_factory=dict)


def _no_jobs(config: StudyConfig) -> dict[Phase, list[Job]]:
    return {}


def _no_markdown(results: dict, figures: dict[str, str]) -> list[str]:
    return []


def _no_figures(results, out: Path) -> dict[str, str]:
    return {}


@dataclass(frozen=True)
class Section:
    """One section of the study.

    Attributes
    ----------
    name : str
        The section's name.
    analyse : callable
        ``analyse(context) -> dict``: the section's entries of the analysis (results.json's
        ``results``), from a :class:`Context`.
    jobs : callable
        ``jobs(config) -> dict of Phase to list of Job``: the jobs it plans (default none).
    markdown : callable
        ``markdown(results, figures) -> list of str``: its lines of report.md, from the
        analysis and the figures' file names (default none).
    figures : callable
        ``figures(study_results, out) -> dict of str to str``: draws its figures into the
        folder ``out`` and returns their file names by key (default none).
    report_rank : int
        Where its lines go in report.md: sections in ascending rank (the reading of the
        results stands at :data:`benchmarks.study.report.READING_RANK`).
    assumptions : bool
        Whether the configuration's scene and sensor assumptions apply to its jobs
        (:func:`benchmarks.study.assumptions.with_assumptions`).
    """

    name: str
    analyse: Callable[[Context], dict]
    jobs: Callable[[StudyConfig], dict[Phase, list[Job]]] = _no_jobs
    markdown: Callable[[dict, dict[str, str]], list[str]] = _no_markdown
    figures: Callable[..., dict[str, str]] = _no_figures
    report_rank: int = 100
    assumptions: bool = True
