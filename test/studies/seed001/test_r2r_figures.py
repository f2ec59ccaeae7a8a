"""
Seed 001's figures: each writes a non-empty PNG, SVG and PDF and plots exactly its input.

And each carries what it needs to be read: configuration ids and population sizes on every
panel or tick, legends outside the axes, log axes for ratios, explicit marks for undefined values
and for good runs, evaluations (not generations) on the fitness curves' x axis.
"""

from __future__ import annotations

import matplotlib.colors as mcolors
import numpy as np
import pytest

from thymio_adapt.studies.seed001 import figures as rf
from thymio_adapt.studies.seed001.measures import Quality, Value

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
INFO = {
    "c08": {"rank": 1, "population": 20},
    "c03": {"rank": 2, "population": 100},
    "c29": {"rank": 3, "population": 60},
}


def _check_files(paths, tmp_path, stem):
    assert [p.name for p in paths] == [f"{stem}.png", f"{stem}.svg", f"{stem}.pdf"]
    png, svg, pdf = (p.read_bytes() for p in paths)
    assert pdf.startswith(b"%PDF")
    assert png.startswith(PNG_MAGIC) and len(png) > 3000
    assert b"<svg" in svg[:2000] and len(svg) > 3000


def _legends(fig):
    return list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]


def _assert_legends_outside(fig):
    """Every legend is drawn and overlaps no axes that holds data."""
    fig.canvas.draw()
    legends = _legends(fig)
    assert legends, "no legend"
    for leg in legends:
        box = leg.get_window_extent()
        for ax in fig.axes:
            if ax.get_visible() and (ax.lines or ax.patches or ax.images or ax.collections):
                assert not box.overlaps(ax.get_window_extent()), (leg, ax.get_title())


def _tick_texts(ax):
    return [t.get_text() for t in ax.get_xticklabels()]


def _assert_ticks_name_configs(ax, info=INFO):
    texts = _tick_texts(ax)
    for c, v in info.items():
        assert any(c in t and f"N={v['population']}" in t for t in texts), (c, texts)


def _assert_ticks_as_large_as_the_rest(ax):
    size = ax.yaxis.label.get_fontsize()
    for t in ax.get_xticklabels() + ax.get_yticklabels():
        assert t.get_fontsize() >= size


def test_quality_figure(tmp_path):
    rng = np.random.default_rng(0)
    med = np.sort(rng.uniform(0, 4.5, 50))[::-1]
    qs = {f"c{i}": Quality(m, m - 0.5, m + 0.3, 20) for i, m in enumerate(med)}
    info = {c: {"rank": i + 1, "population": (20, 60, 100)[i % 3]} for i, c in enumerate(qs)}
    fig = rf.quality_figure(qs, {"best": ["c0", "c1"]}, info, "among the 50 configurations")
    ax = fig.axes[0]
    line = ax.lines[0]
    assert len(line.get_xdata()) == 50 and np.allclose(line.get_ydata(), med)
    _assert_ticks_name_configs(ax, info)
    assert "among the 50 configurations" in ax.get_xlabel()
    _assert_legends_outside(fig)
    paths = rf.plot_quality(
        qs, tmp_path / "fig2.png", groups={"best": ["c0", "c1"], "median": ["c20", "c21"]}
    )
    _check_files(paths, tmp_path, "fig2")


def _strips():
    rng = np.random.default_rng(1)
    return {
        1: {
            "c08": [rng.integers(0, 9, 10) for _ in range(5)],
            "c03": [rng.integers(0, 12, 10) for _ in range(5)],
        },
        4: {
            "c08": [rng.integers(0, 12, 12) for _ in range(5)],
            "c03": [rng.integers(0, 12, 8) for _ in range(4)],
        },
    }


def test_strips_figure_plots_every_individual(tmp_path):
    strips = _strips()
    fig = rf.strips_figure(strips)
    images = [im for ax in fig.axes for im in ax.images]
    assert len(images) == 4
    total = sum(int(np.ma.count(im.get_array())) for im in images)
    assert total == 5 * 10 + 5 * 10 + 5 * 12 + 4 * 8
    # first panel: runs sorted by their sum, each run sorted ascending
    m = np.ma.filled(images[0].get_array().astype(float), np.nan)
    assert np.all(np.diff(np.nansum(m, axis=1)) >= 0) and np.all(np.diff(m, axis=1) >= 0)
    _check_files(rf.plot_strips(strips, tmp_path / "fig3"), tmp_path, "fig3")


def test_strips_figure_marks_good_runs_and_names_every_panel():
    strips, threshold = _strips(), 9.0
    fig = rf.strips_figure(strips, vmax=12.0, threshold=threshold, info=INFO,
                           rank_scope="among the 2 configurations")
    panels = [ax for ax in fig.axes if ax.images]
    assert len(panels) == 4
    for ax in panels:
        title = ax.get_title()
        c = "c08" if "c08" in title else "c03"
        assert c in title and f"N={INFO[c]['population']}" in title
    by_panel = {}
    for ax, (s, c) in zip(panels, [(1, "c08"), (1, "c03"), (4, "c08"), (4, "c03")]):
        marks = [ln for ln in ax.lines if ln.get_label() == "good run"]
        n_marked = sum(len(ln.get_xdata()) for ln in marks)
        by_panel[(s, c)] = n_marked
        assert n_marked == sum(int(np.max(r) >= threshold) for r in strips[s][c])
        m = np.ma.filled(ax.images[0].get_array().astype(float), np.nan)
        for ln in marks:  # on the best individual of each marked run
            for x, y in zip(ln.get_xdata(), ln.get_ydata()):
                assert m[int(y), int(x)] == np.nanmax(m[int(y)]) >= threshold
    assert by_panel[(1, "c08")] == 0 and sum(by_panel.values()) > 0
    cbar = [ax for ax in fig.axes if not ax.images and ax.lines]
    assert any(np.allclose(ln.get_ydata(), threshold) for ax in cbar for ln in ax.lines)
    assert "among the 2 configurations" in fig.get_suptitle()
    _assert_legends_outside(fig)


RATIOS = {
    2: {
        "c08": {"SRR": Value(0.8), "PFR": Value(1.2), "SR": (0.5, 0.4), "PF": (0.3, 0.25)},
        "c03": {"SRR": Value(0.0), "PFR": 2.0, "SR": (0.2, 0.0), "PF": (0.4, 0.2)},
        "c29": {"SRR": Value.undefined("SR is 0"), "PFR": 1.0, "SR": (0.0, 0.1),
                "PF": (0.5, 0.5)},
    },
    4: {
        "c08": {"SRR": {"value": 1.5, "reason": None}, "PFR": 1.1},
        "c03": {"SRR": 4.0, "PFR": Value(3.0)},
        "c29": {"SRR": None, "PFR": Value(8.0), "SR": (0.0, 0.75)},
    },
}


def test_ratios_figure_log_axis_and_explicit_marks(tmp_path):
    fig = rf.ratios_figure(RATIOS, INFO, "among the 3 configurations", "good: fitness >= 9")
    axes = [ax for ax in fig.axes if ax.patches]
    assert len(axes) == 2
    for ax in axes:
        assert ax.get_yscale() == "log"
        _assert_ticks_name_configs(ax)
        _assert_ticks_as_large_as_the_rest(ax)
        assert "good: fitness >= 9" in ax.get_title()
    # bars from 1 to each positive ratio (0 and undefined are not bars)
    heights = [sorted(round(p.get_height() + 1.0, 6) for p in ax.patches) for ax in axes]
    assert heights == [[0.8, 1.0, 1.2, 2.0], [1.1, 1.5, 3.0, 4.0, 8.0]]
    texts = [[t.get_text() for t in ax.texts] for ax in axes]
    # the undefined SRR of c29 with the SR values it could not be computed from, and SRR 0
    assert texts[0] == ["n/a\nSR 0→0.1", "0\nSR 0.2→0"]
    assert texts[1] == ["n/a\nSR 0→0.75"]
    markers = [[ln.get_marker() for ln in ax.lines if ln.get_marker() in ("o", "v")]
               for ax in axes]
    assert markers == [["o", "v"], ["o"]]
    _assert_legends_outside(fig)
    _check_files(rf.plot_ratios(RATIOS, tmp_path / "fig4"), tmp_path, "fig4")


def test_lsi_figure(tmp_path):
    lsi = {
        2: {c: Value(0.05 * i - 0.2) for i, c in enumerate(INFO)},
        4: {c: 0.03 * i for i, c in enumerate(INFO)},
    }
    lsi[4]["c03"] = None
    fig = rf.lsi_figure(lsi, INFO, "among the 3 configurations")
    assert [len(ax.patches) for ax in fig.axes] == [3, 2]
    assert sorted(p.get_height() for p in fig.axes[0].patches) == pytest.approx(
        sorted(0.05 * i - 0.2 for i in range(3))
    )
    assert [t.get_text() for t in fig.axes[1].texts] == ["n/a"]
    for ax in fig.axes:
        _assert_ticks_name_configs(ax)
        _assert_ticks_as_large_as_the_rest(ax)
    _check_files(rf.plot_lsi(lsi, tmp_path / "fig5"), tmp_path, "fig5")


def test_lsi_pairs_figure(tmp_path):
    naive = {"c08": (0.1, 0.2), "c03": (-0.1, 0.0), "c29": (None, 0.3)}
    split = {"c08": (0.12, 0.1), "c03": (-0.05, 0.02)}
    rel = {"naive": {"r": 0.6, "p_value": 0.01, "n": 2},
           "split_baseline": {"r": 0.1, "p_value": 0.7, "p_permutation": 0.69, "n": 2},
           "shared_baseline_permutation": {"r": 0.6, "p_permutation": 0.4, "n": 2}}
    fig = rf.lsi_pairs_figure(naive, split, rel, INFO)
    ax = fig.axes[0]
    assert [len(ln.get_xdata()) for ln in ax.lines[:2]] == [2, 2]
    labels = [t.get_text() for t in ax.texts]
    assert labels == ["c08, N=20", "c03, N=100"]
    legend = " ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert "biased" in legend and "r = 0.60" in legend and "p = 0.4" in legend
    _assert_legends_outside(fig)
    _check_files(rf.plot_lsi_pairs(naive, split, rel, tmp_path / "pairs", INFO), tmp_path,
                 "pairs")


def test_curves_figure_over_evaluations_colour_per_configuration(tmp_path):
    rng = np.random.default_rng(2)
    curves = {  # N=20 runs 50 generations of a 1000-evaluation budget, N=100 runs 10
        "c08": {1: rng.uniform(0, 3, (6, 50)), 4: rng.uniform(0, 4, (6, 50))},
        "c03": {1: rng.uniform(0, 3, (5, 10)), 4: rng.uniform(0, 4, (5, 10))},
    }
    fig = rf.curves_figure(curves, INFO)
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.lines]
    assert len(panels) == 2
    colours = []
    for ax, c in zip(panels, curves):
        n = INFO[c]["population"]
        assert c in ax.get_title() and f"N={n}" in ax.get_title()
        lines = [ln for ln in ax.lines if len(ln.get_xdata()) > 1]
        assert len(lines) == 2
        for ln, k in zip(lines, (1, 4)):
            g = len(curves[c][k][0])
            assert np.allclose(ln.get_xdata(), (np.arange(g) + 1) * n)  # evaluations
            assert np.allclose(ln.get_ydata(), np.median(curves[c][k], axis=0))
        # the same colour for a configuration's group sizes, a line style per group size
        assert mcolors.same_color(lines[0].get_color(), lines[1].get_color())
        assert lines[0].get_linestyle() != lines[1].get_linestyle()
        colours.append(lines[0].get_color())
        assert "evaluation" in ax.get_xlabel()
    assert not mcolors.same_color(colours[0], colours[1])
    assert panels[0].get_xlim() == panels[1].get_xlim()  # the same budget axis
    _assert_legends_outside(fig)
    _check_files(rf.plot_curves(curves, tmp_path / "curves", INFO), tmp_path, "curves")


def test_svg_output_is_deterministic(tmp_path):
    lsi = {2: {"c08": 0.1, "c03": -0.05}, 4: {"c08": 0.2, "c03": 0.0}}
    a = rf.plot_lsi(lsi, tmp_path / "a", INFO)
    b = rf.plot_lsi(lsi, tmp_path / "b", INFO)
    assert a[1].read_bytes() == b[1].read_bytes()
    assert a[0].read_bytes() == b[0].read_bytes()
