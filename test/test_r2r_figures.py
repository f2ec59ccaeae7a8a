"""Seed 001's figures: each writes a non-empty PNG, SVG and PDF and plots exactly its input."""

from __future__ import annotations

import numpy as np
import pytest

from thymio_adapt.studies.seed001 import figures as rf
from thymio_adapt.studies.seed001.measures import Quality, Value

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _check_files(paths, tmp_path, stem):
    assert [p.name for p in paths] == [f"{stem}.png", f"{stem}.svg", f"{stem}.pdf"]
    png, svg, pdf = (p.read_bytes() for p in paths)
    assert pdf.startswith(b"%PDF")
    assert png.startswith(PNG_MAGIC) and len(png) > 3000
    assert b"<svg" in svg[:2000] and len(svg) > 3000


def test_quality_figure(tmp_path):
    rng = np.random.default_rng(0)
    med = np.sort(rng.uniform(0, 4.5, 50))[::-1]
    qs = {f"c{i}": Quality(m, m - 0.5, m + 0.3, 20) for i, m in enumerate(med)}
    fig = rf.quality_figure(qs)
    ax = fig.axes[0]
    line = ax.lines[0]
    assert len(line.get_xdata()) == 50 and np.allclose(line.get_ydata(), med)
    paths = rf.plot_quality(
        qs, tmp_path / "fig2.png", groups={"best": ["c0", "c1"], "median": ["c20", "c21"]}
    )
    _check_files(paths, tmp_path, "fig2")


def test_strips_figure_plots_every_individual(tmp_path):
    rng = np.random.default_rng(1)
    strips = {
        1: {
            1: [rng.integers(0, 12, 10) for _ in range(5)],
            21: [rng.integers(0, 12, 10) for _ in range(5)],
        },
        4: {
            1: [rng.integers(0, 12, 12) for _ in range(5)],
            21: [rng.integers(0, 12, 8) for _ in range(4)],
        },
    }
    fig = rf.strips_figure(strips)
    images = [im for ax in fig.axes for im in ax.images]
    assert len(images) == 4
    total = sum(int(np.ma.count(im.get_array())) for im in images)
    assert total == 5 * 10 + 5 * 10 + 5 * 12 + 4 * 8
    # first panel: runs sorted by their sum, each run sorted ascending
    m = np.ma.filled(images[0].get_array().astype(float), np.nan)
    assert np.all(np.diff(np.nansum(m, axis=1)) >= 0) and np.all(np.diff(m, axis=1) >= 0)
    _check_files(rf.plot_strips(strips, tmp_path / "fig3"), tmp_path, "fig3")


def test_ratios_figure_draws_defined_values_and_marks_undefined(tmp_path):
    ratios = {
        2: {
            1: {"SRR": Value(0.8), "PFR": Value(1.2)},
            29: {"SRR": Value.undefined("SR is 0"), "PFR": 2.0},
        },
        4: {
            1: {"SRR": {"value": 1.5, "reason": None}, "PFR": 1.1},
            29: {"SRR": None, "PFR": Value(3.0)},
        },
    }
    fig = rf.ratios_figure(ratios)
    heights = [sorted(round(p.get_height() + 1.0, 6) for p in ax.patches) for ax in fig.axes]
    assert heights == [
        [0.8, 1.2, 2.0],
        [1.1, 1.5, 3.0],
    ]  # 3 defined values per panel (bars from 1)
    na = [[t.get_text() for t in ax.texts] for ax in fig.axes]
    assert na == [["n/a"], ["n/a"]]
    _check_files(rf.plot_ratios(ratios, tmp_path / "fig4"), tmp_path, "fig4")


def test_lsi_figure(tmp_path):
    lsi = {
        2: {c: Value(0.05 * c - 0.2) for c in range(1, 11)},
        4: {c: 0.03 * c for c in range(1, 11)},
    }
    lsi[4][5] = None
    fig = rf.lsi_figure(lsi)
    assert [len(ax.patches) for ax in fig.axes] == [10, 9]
    assert sorted(p.get_height() for p in fig.axes[0].patches) == pytest.approx(
        sorted(0.05 * c - 0.2 for c in range(1, 11))
    )
    _check_files(rf.plot_lsi(lsi, tmp_path / "fig5"), tmp_path, "fig5")


def test_curves_figure(tmp_path):
    rng = np.random.default_rng(2)
    curves = {
        "1 robot": rng.uniform(0, 3, (6, 40)).cumsum(axis=1) / 40,
        "4 robots": rng.uniform(0, 4, (6, 40)).cumsum(axis=1) / 40,
    }
    fig = rf.curves_figure(curves)
    lines = fig.axes[0].lines
    assert [len(ln.get_xdata()) for ln in lines] == [40, 40]
    assert np.allclose(lines[1].get_ydata(), np.median(curves["4 robots"], axis=0))
    _check_files(rf.plot_curves(curves, tmp_path / "curves"), tmp_path, "curves")


def test_svg_output_is_deterministic(tmp_path):
    lsi = {2: {1: 0.1, 2: -0.05}, 4: {1: 0.2, 2: 0.0}}
    a = rf.plot_lsi(lsi, tmp_path / "a")
    b = rf.plot_lsi(lsi, tmp_path / "b")
    assert a[1].read_bytes() == b[1].read_bytes()
    assert a[0].read_bytes() == b[0].read_bytes()
