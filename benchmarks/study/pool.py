"""Running plans' jobs: each distinct job once, bundled by scene, in this process, a process
pool or a Ray cluster, through the on-disk cache; results by phase, in job order.

Three back ends run the same bundles (:func:`by_scene`) through :func:`timed_entries`, so a
run gives the same results on any of them: this process (``workers`` 1), ``workers`` spawned
processes, or one Ray task of one CPU per bundle (``ray``: ``"auto"``, ``"ray://host:10001"``
or ``"local"``, a local instance of ``workers`` CPUs; :func:`benchmarks.dataset.backends.ray_session`).
Several plans (a sweep's studies) run side by side as one set of bundles: a scene that two
plans share is one bundle, which renders its views once (:func:`benchmarks.study.frames.cached_views`)
and extracts each plan's fitted fixes from them.
"""

from __future__ import annotations

import contextlib
import json
import logging
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from benchmarks.dataset.backends import ray_session
from sim.serialize import to_dict

from .fixes import ColourFix
from .frames import Job, cached_run, fix_states, release_renderer, render_size, scene_key
from .keys import Phase
from .planning import Plan

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
#: Retries of a Ray task whose worker died (a node lost); a task that raises is not retried.
RAY_RETRIES = 2


def execute(plan: Plan, root: str | None, workers: int,
            progress: Callable[[str, int], object] | None = None,
            costs: dict[str, float] | None = None, ray: str | None = None) -> dict[Phase, list[dict]]:
    """Run (or read from the cache) every job; returns results by phase, in job order.

    ``progress(description, total)`` makes one progress bar per section (scenario 1,
    scenario 2, effects, multi-object scenes), each advanced as its jobs finish. ``costs``,
    when given, is filled with the CPU seconds each section's jobs took in the workers (a
    scene's renders are charged to the first job of its bundle that needs them, see
    :func:`by_scene`; a job read from the cache costs next to nothing). ``ray``: the address
    of a Ray cluster to run the bundles on (see the module notes); None runs them here.
    """
    return execute_plans([plan], root, workers, progress, None if costs is None else [costs], ray)[0]


def execute_plans(plans: list[Plan], root: str | None, workers: int,
                  progress: Callable[[str, int], object] | None = None,
                  costs: list[dict[str, float]] | None = None,
                  ray: str | None = None) -> list[dict[Phase, list[dict]]]:
    """:func:`execute` of several plans side by side, one set of bundles for all of them (a
    job that two plans share with the same fitted fixes runs once); results per plan, and
    ``costs[p]`` for plan ``p``, as :func:`execute` gives them."""
    order = [(p, phase, i, job) for p, plan in enumerate(plans)
             for phase, jobs in plan.jobs.items() for i, job in enumerate(jobs)]
    results = [{phase: [None] * len(jobs) for phase, jobs in plan.jobs.items()} for plan in plans]
    order, copies = _distinct(order, lambda e: (_job_key(e[-1]), _states_key(e[-1], plans[e[0]].fixes)))
    bars = {}
    if progress:
        for _, phase, _, _ in order:
            bars.setdefault(phase.section, 0)
            bars[phase.section] += 1
        bars = {g: progress(g, n) for g, n in bars.items()}
    bundles = by_scene(order)
    for bundle, done in _run_bundles([[(j, plans[p].fixes) for p, _, _, j in b] for b in bundles],
                                     root, workers, ray):
        for (p, phase, i, _), (result, cpu_s) in zip(bundles[bundle], done, strict=True):
            results[p][phase][i] = result
            if bars:
                bars[phase.section].update(1)
            if costs is not None:
                costs[p][phase.section] = costs[p].get(phase.section, 0.0) + cpu_s
    for bar in bars.values():
        bar.close()
    for (p, phase, i), (first_p, first_phase, first) in copies.items():
        results[p][phase][i] = results[first_p][first_phase][first]
    return results


def _run_bundles(bundles: list[list[tuple[Job, dict]]], root: str | None, workers: int,
                 ray: str | None) -> Iterator[tuple[int, list[tuple[dict, float]]]]:
    """``(index, timed results)`` of each bundle (:func:`timed_entries`), as bundles finish."""
    if ray is not None:
        yield from _ray_bundles(bundles, root, workers, ray)
    elif workers <= 1:
        for b, bundle in enumerate(bundles):
            yield b, timed_entries(bundle, root)
        release_renderer()
    else:
        context = multiprocessing.get_context("spawn")  # EGL contexts do not survive fork
        with _one_thread_per_worker(), \
                ProcessPoolExecutor(workers, mp_context=context, initializer=_quiet) as pool:
            futures = {pool.submit(timed_entries, bundle, root): b for b, bundle in enumerate(bundles)}
            for future in as_completed(futures):
                yield futures[future], future.result()


def _ray_bundles(bundles: list[list[tuple[Job, dict]]], root: str | None, workers: int,
                 address: str) -> Iterator[tuple[int, list[tuple[dict, float]]]]:
    """The bundles as Ray tasks of one CPU each on the cluster at ``address`` (``"local"``: a
    local instance of ``workers`` CPUs); a failed task fails the run, the others cancelled."""
    with ray_session(address, workers) as ray:
        task = ray.remote(ray_bundle_task).options(num_cpus=1, max_retries=RAY_RETRIES)
        pending = {task.remote(bundle, root): b for b, bundle in enumerate(bundles)}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    yield pending.pop(ref), ray.get(ref)
        finally:
            for ref in pending:  # interrupted or failed: the cluster drops the bundles not yet run
                ray.cancel(ref)


def ray_bundle_task(bundle: list[tuple[Job, dict]], root: str | None) -> list[tuple[dict, float]]:
    """:func:`timed_entries` in a Ray worker (one thread for OpenMP and BLAS, as Ray sets for a
    task of one CPU; EGL rendering), its renderer closed at the end (the next task may show
    another scene)."""
    _quiet()
    try:
        return timed_entries(bundle, root)
    finally:
        release_renderer()


def by_scene(order: list) -> list[list]:
    """``order``'s entries (a place, the job last: ``(phase, index, job)``, or
    ``(plan, phase, index, job)`` for several plans) in bundles of one scene each
    (:func:`benchmarks.study.frames.scene_key`), the costliest first (most views, so that the
    long turntable scenes do not finish last); within a bundle, jobs of the same light and
    colour camera follow each other.

    One process runs a bundle: it uploads the scene once and renders each view once, every
    sensor, fix and phase that sees the view reusing its passes.
    """
    bundles: dict[tuple, list] = {}
    for entry in order:
        bundles.setdefault(scene_key(entry[-1]), []).append(entry)

    def camera(entry) -> tuple:
        k = render_size(entry[-1].sensor)
        return entry[-1].lighting, k.width, k.height, k.fx

    def views(bundle) -> int:
        return sum(e[-1].views * (len(e[-1].cameras) if e[-1].kind == "turntable" else 1) for e in bundle)

    return sorted((sorted(b, key=camera) for b in bundles.values()), key=views, reverse=True)


def timed_bundle(jobs: list[Job], root: str | None, fixes: dict[str, ColourFix]) -> list[tuple[dict, float]]:
    """:func:`timed_entries` of ``jobs`` (one scene's), all under ``fixes``."""
    return timed_entries([(job, fixes) for job in jobs], root)


def timed_entries(entries: list[tuple[Job, dict[str, ColourFix]]], root: str | None) -> list[tuple[dict, float]]:
    """:func:`benchmarks.study.frames.cached_run` of each ``(job, fixes)`` of ``entries`` (one
    scene's, of one plan or several), in order, with each job's CPU seconds (this process's,
    render threads included)."""
    out = []
    for job, fixes in entries:
        start = time.process_time()
        result = cached_run(job, root, fixes)
        out.append((result, time.process_time() - start))
    return out


def _job_key(job: Job) -> str:
    return json.dumps(to_dict(job), sort_keys=True, default=str)


def _states_key(job: Job, fixes: dict[str, ColourFix]) -> str:
    return json.dumps(fix_states(job, fixes), sort_keys=True, default=str)


def _distinct(order: list, key: Callable[[tuple], object] = lambda entry: _job_key(entry[-1])) -> tuple[list, dict]:
    """The entries of ``order`` (each a place, then its job last) that differ by ``key`` (the
    first of each; default: the job), and where each repeat takes its result from (its place
    to the first's): phases share settings (the rig with no effect is both ``effects/none``
    and ``shapley/none``), and the same job run twice would only cost twice."""
    seen: dict = {}
    distinct, copies = [], {}
    for entry in order:
        k = key(entry)
        if k in seen:
            copies[entry[:-1]] = seen[k]
        else:
            seen[k] = entry[:-1]
            distinct.append(entry)
    return distinct, copies


@contextlib.contextmanager
def _one_thread_per_worker():
    """Workers inherit the environment when spawned: one thread each for OpenMP and BLAS
    (open3d, numpy, torch), so that N workers use N cores rather than fighting over them.
    Values the user set are kept."""
    added = [v for v in THREAD_VARIABLES if v not in os.environ]
    os.environ.update({v: "1" for v in added})
    try:
        yield
    finally:
        for v in added:
            os.environ.pop(v, None)


def _quiet() -> None:
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    logging.getLogger().setLevel(logging.WARNING)
