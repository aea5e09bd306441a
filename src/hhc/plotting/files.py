"""Writing figures: every figure as PNG and SVG, several figures in parallel.

Drawing is most of the time of a command that writes figures (``hhc limits``: four figures,
eight draws, against 0.2 s of analysis), so :func:`save_figures` draws them in forked
worker processes where the platform forks (Linux) and more than one CPU is free. A figure
is laid out by the code that builds it (``tight_layout`` or a layout engine) and saved as
laid out: nothing is cropped at save time, so each format costs one draw.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

__all__ = ["DPI", "FORMATS", "new_figure", "save_figure", "save_figures", "worker_count"]

#: The formats every figure is written in.
FORMATS = ("png", "svg")
#: The PNGs' resolution, dots per inch. Figures are made at it too, so that their layout
#: (``tight_layout``) measures the text with the renderer and at the size the PNG draws it:
#: the text extents and the mathtext of the log-axis ticks are then reused, not redone.
DPI = 150

FigureJob = tuple[str, Callable[[], Figure]]


def new_figure(**kwargs: Any) -> Figure:
    """A :class:`~matplotlib.figure.Figure` at :data:`DPI` (``kwargs`` as Figure takes them)
    on an Agg canvas of its own: its layout pass and its PNG draw then share one renderer,
    and with it the measured text (5 % of the drawing time of ``hhc limits``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(dpi=DPI, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, out_dir: Path, stem: str) -> list[Path]:
    """Save ``fig`` as ``stem``.png and ``stem``.svg in ``out_dir``; return the paths."""
    paths = []
    for ext in FORMATS:
        path = Path(out_dir) / f"{stem}.{ext}"
        fig.savefig(path, dpi=DPI)
        paths.append(path)
    return paths


def worker_count(jobs: int) -> int:
    """How many processes draw ``jobs`` figures, at most one a figure: this one and one more
    for each CPU that is idle (the CPUs this process may use less the 1-minute load
    average: on a machine already busy, extra processes only repeat each one's start-up
    work). ``HHC_FIGURE_WORKERS`` (a whole number >= 1; 1: draw in this process) sets it;
    anything else leaves the choice to hhc. 1 where the platform does not fork safely (only
    Linux forks here) and, unless set, while this process runs other Python threads (a
    lock one of them holds would stay held in the child)."""
    if not (sys.platform.startswith("linux") and hasattr(os, "fork")):
        return 1
    wanted = os.environ.get("HHC_FIGURE_WORKERS", "").strip()
    if wanted.isdigit() and int(wanted) > 0:
        return min(int(wanted), jobs)
    import threading

    if threading.active_count() > 1:
        return 1
    cpus = len(os.sched_getaffinity(0))
    idle = cpus - os.getloadavg()[0]
    return max(1, min(cpus, jobs, 1 + math.floor(idle)))


def _draw(jobs: Sequence[FigureJob], index: int, out_dir: Path) -> None:
    stem, build = jobs[index]
    save_figure(build(), out_dir, stem)


def save_figures(jobs: Sequence[FigureJob], out_dir: str | Path) -> list[Path]:
    """Build and save each ``(stem, build)`` job's figure as PNG and SVG in ``out_dir``;
    return the paths in the jobs' order (PNG then SVG of each).

    With :func:`worker_count` above 1, forked workers and this process take the jobs one at a
    time from a shared queue (list the dearest first). A job a worker did not finish (it
    failed or was killed) is drawn again here, so its error is raised here, as one would be
    without workers.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.{ext}" for stem, _ in jobs for ext in FORMATS]
    workers = worker_count(len(jobs)) if len(jobs) < 256 else 1  # a job is one byte
    if workers <= 1:
        for i in range(len(jobs)):
            _draw(jobs, i, out)
        return paths
    done = _draw_forked(jobs, out, workers)
    for i in range(len(jobs)):
        if i not in done:
            _draw(jobs, i, out)
    return paths


def _draw_forked(jobs: Sequence[FigureJob], out: Path, workers: int) -> set[int]:
    """Draw the jobs in ``workers - 1`` forked children and this process; the indices of the
    jobs that were drawn to the end."""
    queue_r, queue_w = os.pipe()  # one byte a job; a one-byte read from a pipe is atomic
    os.write(queue_w, bytes(range(len(jobs))))
    os.close(queue_w)
    done_r, done_w = os.pipe()  # the children's finished jobs, one byte each
    import matplotlib.backends.backend_agg
    import matplotlib.backends.backend_svg  # noqa: F401  imported once, here, not in each child

    sys.stdout.flush()  # a child must not write this process's buffered output again
    sys.stderr.flush()
    children: list[int] = []
    done: set[int] = set()
    try:
        for _ in range(workers - 1):
            with warnings.catch_warnings():  # Python >= 3.12 warns on fork with threads
                warnings.simplefilter("ignore", DeprecationWarning)
                pid = os.fork()
            if pid == 0:  # a worker: draw until the queue is empty, report each job done
                code = 1
                try:
                    os.close(done_r)
                    while job := os.read(queue_r, 1):
                        _draw(jobs, job[0], out)
                        os.write(done_w, job)
                    code = 0
                finally:
                    os._exit(code)  # no traceback and no exit handlers: this process redraws
            children.append(pid)
        os.close(done_w)
        done_w = -1
        while job := os.read(queue_r, 1):
            _draw(jobs, job[0], out)
            done.add(job[0])
    finally:
        for pid in children:
            os.waitpid(pid, 0)
        if done_w >= 0:
            os.close(done_w)
        os.close(queue_r)
        reported = b""
        while chunk := os.read(done_r, 4096):
            reported += chunk
        os.close(done_r)
    return done | set(reported)
