"""Figures are written whole: PNG and SVG of each, laid out (nothing clipped), drawn in
parallel where the platform forks, and a failure in a worker is raised as without one."""

import os
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox

from hhc.analysis.limits import limits_study
from hhc.plotting import files
from hhc.plotting.limits import LIMITS_FIGURES, write_limits_figures

FORKS = sys.platform.startswith("linux") and hasattr(os, "fork")


@pytest.fixture(scope="module")
def study():
    return limits_study()


def _inside(fig: Figure) -> bool:
    """Every drawn artist's extent (inches) lies inside the figure (what tight_layout and
    nothing else now guarantee: savefig no longer crops)."""
    fig.canvas.draw_idle()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    box = fig.get_tightbbox(renderer)
    page = Bbox.from_bounds(0, 0, *fig.get_size_inches())
    return bool(
        box.x0 >= page.x0 - 1e-9
        and box.y0 >= page.y0 - 1e-9
        and box.x1 <= page.x1 + 1e-9
        and box.y1 <= page.y1 + 1e-9
    )


def test_limits_figures_not_clipped(study):
    from hhc.plotting.limits import plot_loop_bode, root_locus_figure, sensitivity_figure

    for fig in (
        root_locus_figure(study),
        sensitivity_figure(study, "P"),
        sensitivity_figure(study, "PI"),
        plot_loop_bode(study),
    ):
        assert _inside(fig), fig.axes[0].get_title()


def test_a_figure_outside_its_page_is_caught():
    # the check above can fail: a label pushed past the right edge
    fig = Figure(figsize=(4, 3))
    ax = fig.add_subplot()
    ax.set_ylabel("far out")
    ax.yaxis.set_label_coords(1.4, 0.5)
    assert not _inside(fig)


def test_limits_figures_same_files_in_workers(study, tmp_path, monkeypatch):
    # three processes for four figures (a worker takes two): the files and the PNG pixels
    # are those drawn in one process
    monkeypatch.setenv("HHC_FIGURE_WORKERS", "3")
    paths = write_limits_figures(study, tmp_path)
    assert [p.name for p in paths] == [f"{s}.{e}" for s in LIMITS_FIGURES for e in ("png", "svg")]
    for p in paths:
        assert p.stat().st_size > 5000
        head = p.read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n" if p.suffix == ".png" else head.startswith(b"<?xml")
    monkeypatch.setenv("HHC_FIGURE_WORKERS", "1")
    serial = write_limits_figures(study, tmp_path / "serial")
    import matplotlib.image as mpimg

    for a, b in zip(paths, serial, strict=True):
        if a.suffix == ".png":
            np.testing.assert_array_equal(mpimg.imread(a), mpimg.imread(b))


@pytest.mark.skipif(not FORKS, reason="figures are drawn in forked workers on Linux only")
def test_worker_count_follows_idle_cpus_and_setting(monkeypatch):
    monkeypatch.delenv("HHC_FIGURE_WORKERS", raising=False)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    import threading

    monkeypatch.setattr(threading, "active_count", lambda: 1)
    for load, workers in ((0.1, 2), (0.9, 2), (1.2, 1), (7.5, 1)):
        monkeypatch.setattr(os, "getloadavg", lambda load=load: (load, load, load))
        assert files.worker_count(4) == workers, load
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert files.worker_count(1) == 1
    import threading

    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert files.worker_count(4) == 2
    monkeypatch.setattr(threading, "active_count", lambda: 2)  # another thread: no fork
    assert files.worker_count(4) == 1
    monkeypatch.setenv("HHC_FIGURE_WORKERS", "1")
    assert files.worker_count(4) == 1
    monkeypatch.setenv("HHC_FIGURE_WORKERS", "3")
    assert files.worker_count(4) == 3 and files.worker_count(2) == 2


def _fig(label):
    fig = Figure(figsize=(3, 2))
    fig.add_subplot().set_title(label)
    return fig


def _broken():
    raise ValueError("figure 'broken': no data")


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_failing_figure_raises_here(tmp_path, monkeypatch, workers):
    # in a worker or here, the failure is this process's exception (the CLI makes it one line)
    monkeypatch.setenv("HHC_FIGURE_WORKERS", workers)
    jobs = [("a", lambda: _fig("a")), ("broken", _broken), ("b", lambda: _fig("b"))]
    with pytest.raises(ValueError, match="broken"):
        files.save_figures(jobs, tmp_path)
    assert not (tmp_path / "broken.png").exists()
