"""
Analysis of recorded runs.

``analyze(dirs, out_dir)`` reads every bag, groups runs by variant (``config.name``, one bag = one
repetition), draws the figures and writes ``summary.json`` (a function of the bags alone: its
``provenance`` is the one each bag recorded at run time) and ``analysis_provenance.json`` (the
software, command, host and date of the analysis).

Modules: :mod:`.load` (find/read/group bags), :mod:`.metrics` (per-run measures),
:mod:`.stats` (t confidence intervals, Welch's test, linear fit), :mod:`.summary` (per-variant
statistics, summary.json), :mod:`.figures` (PNG figures), :mod:`.sources` (who learned from whom:
the source matrix per variant, ``max_source_share``, the ``sources`` figure).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, Iterable

from thymio_adapt.analysis.load import AnalysisError, LoadResult, lifetime, load_runs
from thymio_adapt.analysis.metrics import RunMetrics, active_count, agreement, run_metrics
from thymio_adapt.analysis.sources import attach_sources, plot_sources
from thymio_adapt.analysis.stats import mean_ci
from thymio_adapt.analysis.summary import build_summary, write_summary

#: the file beside summary.json naming the process that made it (version, command, host, date);
#: kept out of summary.json so that the summary of the same bags is byte-identical
ANALYSIS_PROVENANCE = "analysis_provenance.json"


def _provenance(loaded) -> dict[str, Any]:
    """
    Who made the results.

    Each bag's provenance, recorded when the run was made (so the same bags give the same
    summary.json whenever and wherever they are analysed).
    """
    from thymio_adapt.bags.bagio import bag_provenance

    runs = {
        str(run.path): bag_provenance(run.path) for rs in loaded.variants.values() for run in rs
    }
    return {"runs": runs}


def write_analysis_provenance(out_dir: str | Path) -> Path:
    """Write :data:`ANALYSIS_PROVENANCE` (who made the summary: this process) into ``out_dir``."""
    import json

    from thymio_adapt.provenance import provenance

    path = Path(out_dir) / ANALYSIS_PROVENANCE
    path.write_text(json.dumps(provenance(), indent=2, sort_keys=True) + "\n")
    return path


def analyze(dirs: Iterable[str | Path] | str | Path, out_dir: str | Path) -> dict[str, Any]:
    """
    Analyse all bags under ``dirs``.

    Writes the figures and ``summary.json`` into ``out_dir`` (created if needed) and returns the
    summary dict (its ``figures`` key lists the PNGs).

    Unreadable bags and bags without usable fitness records are skipped (listed under
    ``skipped``); raises :class:`AnalysisError` when nothing is left.
    """
    from thymio_adapt.analysis.figures import draw_all

    loaded: LoadResult = load_runs(dirs)
    skipped = list(loaded.skipped)
    per_variant: dict[str, list[RunMetrics]] = {}
    lifetimes: dict[str, int | None] = {}
    records: dict[str, list] = {}  # per variant, the fitness records of each run (for .sources)
    configs: dict[str, object] = {}
    for name, runs in loaded.variants.items():
        for run in runs:
            try:
                metrics = run_metrics(run)
            except ValueError as exc:
                warnings.warn(f"skipping run: {exc}", stacklevel=2)
                skipped.append({"path": str(run.path), "error": str(exc)})
                continue
            per_variant.setdefault(name, []).append(metrics)
            records.setdefault(name, []).append(run.fitness)
            lifetimes.setdefault(name, lifetime(run.config))
            configs.setdefault(name, run.config)  # for the readable labels
    if not per_variant:
        raise AnalysisError(
            "no bag holds usable fitness records: " + "; ".join(s["error"] for s in skipped)
        )
    summary = build_summary(per_variant, lifetimes, skipped, configs=configs)
    attach_sources(summary, records)  # who learned from whom
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary["provenance"] = _provenance(loaded)
    summary["figures"] = draw_all(summary["variants"], out)
    sources_figure = plot_sources(summary["variants"], out / "sources")
    if sources_figure is not None:
        summary["figures"] += [p.name for p in sources_figure]
    write_summary(summary, out)
    write_analysis_provenance(out)
    return summary


__all__ = [
    "AnalysisError",
    "RunMetrics",
    "active_count",
    "agreement",
    "ANALYSIS_PROVENANCE",
    "analyze",
    "build_summary",
    "load_runs",
    "mean_ci",
    "run_metrics",
    "write_analysis_provenance",
    "write_summary",
]
