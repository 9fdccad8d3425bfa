"""Analysis of a finished study: Sobol and Morris sensitivity (SALib), Monte Carlo
uncertainty (quantiles, ECDF, the probability of meeting a threshold).

Our code only evaluates; SALib analyses the samples that :mod:`designs` drew, in
design order. Tables are written as CSV and the whole analysis as ``analysis.json``.
"""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from SALib.analyze import morris as morris_analyze
from SALib.analyze import sobol as sobol_analyze

from mtbsim.app.figures.axes import display_unit, metric_label, metric_words
from mtbsim.app.studies import designs
from mtbsim.app.studies.spec import Study
from mtbsim.app.studies.store import BOOK_COLUMNS, STATUS_OK, metric_unit

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
"""Quantiles reported by the Monte Carlo analysis."""

SOBOL_WIDE = 0.1
"""Half-width of a 95 % confidence interval of a Sobol index above which the analysis
warns. Estimate: with indices in [0, 1], an interval of ±0.1 no longer ranks inputs of
similar weight (the Ishigami test reaches ±0.05 with N = 1024)."""


def metric_columns(study: Study, runs: pd.DataFrame) -> list[str]:
    """The numeric metric columns of a runs table."""
    inputs = {i.key for i in study.inputs}
    return [c for c in runs.columns if c not in inputs and c not in BOOK_COLUMNS
            and pd.api.types.is_numeric_dtype(runs[c])]


def sobol_indices(study: Study, runs: pd.DataFrame, metric: str) -> dict:
    """First- and total-order Sobol indices with 95 % confidence intervals."""
    y = runs[metric].to_numpy(float)
    # SALib draws its bootstrap unseeded for seed 0: derive a non-zero seed
    seed = int(np.random.default_rng(study.seed).integers(1, 2**31))
    res = sobol_analyze.analyze(designs.unit_problem(study), y,
                                calc_second_order=study.second_order, conf_level=0.95,
                                seed=seed)
    return {inp.key: {"S1": float(res["S1"][i]), "S1_conf": float(res["S1_conf"][i]),
                      "ST": float(res["ST"][i]), "ST_conf": float(res["ST_conf"][i])}
            for i, inp in enumerate(study.inputs)}


def sobol_warnings(study: Study, indices: dict) -> list[str]:
    """One line per metric whose Sobol intervals are wide (:data:`SOBOL_WIDE`) or whose
    indices leave [0, 1] by more than their interval: the estimate is noise."""
    out = []
    for metric, table in indices.items():
        widest = max(((v[f"{n}_conf"], n, key) for key, v in table.items()
                      for n in ("S1", "ST")), default=None)
        outside = [f"{n} of {key} = {v[n]:.3g}" for key, v in table.items()
                   for n in ("S1", "ST")
                   if v[n] + v[f"{n}_conf"] < 0 or v[n] - v[f"{n}_conf"] > 1]
        if widest is None or not (widest[0] > SOBOL_WIDE or outside):
            continue
        conf, name, key = widest
        text = (f"sobol: {metric}: wide 95 % confidence intervals with N = "
                f"{study.samples} base samples (largest ±{conf:.2g}, {name} of {key}")
        text += f"; outside [0, 1]: {', '.join(outside)})" if outside else ")"
        out.append(text + "; raise design.samples (a power of two, e.g. 512 or more)")
    return out


def morris_indices(study: Study, runs: pd.DataFrame, metric: str) -> dict:
    """Morris elementary effects per unit of each input's range (mu*, sigma)."""
    x = designs.unit_samples(study)
    y = runs[metric].to_numpy(float)
    res = morris_analyze.analyze(designs.unit_problem(study), x, y, conf_level=0.95,
                                 num_levels=study.levels, seed=study.seed)
    return {inp.key: {"mu": float(res["mu"][i]), "mu_star": float(res["mu_star"][i]),
                      "sigma": float(res["sigma"][i]),
                      "mu_star_conf": float(res["mu_star_conf"][i])}
            for i, inp in enumerate(study.inputs)}


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (95 % by default)."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


def uncertainty(study: Study, runs: pd.DataFrame, metrics: list[str]) -> dict:
    """Per metric: mean, standard deviation, quantiles over the finished runs; and the
    probability of each threshold of the study file over all runs (a failed run does
    not meet it), with its Wilson interval."""
    ok = runs["status"] == STATUS_OK
    out = {}
    for m in metrics:
        y = runs.loc[ok, m].to_numpy(float)
        entry = {"unit": metric_unit(m), "runs": int(ok.sum()),
                 "failed": int((~ok).sum()), "mean": float(np.mean(y)),
                 "std": float(np.std(y, ddof=1)) if len(y) > 1 else math.nan,
                 "quantiles": {f"{q:g}": float(np.quantile(y, q)) for q in QUANTILES}}
        if m in study.thresholds:
            side, value = study.thresholds[m]
            met = (y < value) if side == "below" else (y > value)
            k, n = int(met.sum()), len(runs)
            entry["threshold"] = {side: value, "probability": k / n,
                                  "interval_95": list(wilson(k, n))}
        out[m] = entry
    return out


def _write_csv(path: Path, header: list[str], rows: list[list]) -> Path:
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)
    tmp.replace(path)
    return path


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=110, pil_kwargs={"compress_level": 1})
    return path


def _panels(n: int, width: float = 4.2, height: float = 3.5):
    """A figure with ``n`` panels, at most three per row (unused ones hidden)."""
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(width * cols, height * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def _label(key: str) -> str:
    return key.rsplit(".", 1)[-1] if "[" not in key else key.split(".", 1)[-1]


def sobol_figure(study: Study, indices: dict, path: Path) -> Path:
    """Bar figure of S1 and ST with confidence intervals, one panel per metric."""
    fig, axes = _panels(len(indices))
    keys = [i.key for i in study.inputs]
    x = np.arange(len(keys))
    for ax, (metric, table) in zip(axes, indices.items(), strict=True):
        for offset, (name, color) in zip((-0.2, 0.2), (("S1", "C0"), ("ST", "C1")),
                                         strict=True):
            ax.bar(x + offset, [table[k][name] for k in keys], 0.4, color=color,
                   yerr=[table[k][f"{name}_conf"] for k in keys], capsize=3,
                   label={"S1": "first order", "ST": "total"}[name])
        ax.set_xticks(x, [_label(k) for k in keys], rotation=30, ha="right")
        ax.set(title=metric_words(metric), ylabel="Sobol index")
        ax.axhline(0, color="k", lw=0.5)
    axes[0].legend()
    return _save(fig, path)


def morris_figure(indices: dict, path: Path) -> Path:
    """mu* against sigma, one panel per metric."""
    fig, axes = _panels(len(indices))
    for ax, (metric, table) in zip(axes, indices.items(), strict=True):
        unit, factor = display_unit(metric)
        for key, v in table.items():
            mu, sigma = v["mu_star"] * factor, v["sigma"] * factor
            ax.errorbar(mu, sigma, xerr=v["mu_star_conf"] * factor, fmt="o")
            ax.annotate(_label(key), (mu, sigma), fontsize=8)
        per = "" if unit == "1" else f", {unit}"
        ax.set(title=metric_words(metric), xlabel=f"mu*{per} per input range",
               ylabel=f"sigma{per}")
    return _save(fig, path)


def ecdf_figure(study: Study, runs: pd.DataFrame, stats: dict, path: Path) -> Path:
    """Empirical CDF of each metric, with its threshold: one panel per metric titled
    in words, lengths in µm and angles in degrees, the number of runs once above."""
    fig, axes = _panels(len(stats), height=3.3)
    ok = runs["status"] == STATUS_OK
    for ax, (metric, entry) in zip(axes, stats.items(), strict=True):
        unit, factor = display_unit(metric)
        y = np.sort(runs.loc[ok, metric].to_numpy(float)) * factor
        ax.step(y, np.arange(1, len(y) + 1) / len(y), where="post")
        if "threshold" in entry:
            side, value = study.thresholds[metric]
            p = entry["threshold"]["probability"]
            shown = "" if unit == "1" else f" {unit}"
            ax.axvline(value * factor, color="C3", ls="--",
                       label=f"{side} {value * factor:.3g}{shown}: P = {p:.2f}")
            ax.legend(fontsize=8)
        ax.set(title=metric_words(metric), xlabel=metric_label(metric, unit),
               ylabel="fraction of runs")
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4))
    failed = int((~ok).sum())
    fig.suptitle(f"{study.name}: {int(ok.sum())} finished runs"
                 + (f", {failed} failed (not shown)" if failed else ""))
    return _save(fig, path)


def analyse_study(study: Study, runs: pd.DataFrame, directory: Path) -> dict:
    """Write the analysis of the study's design; returns it (also ``analysis.json``).

    Sobol and Morris need every run: with failed or missing runs they are skipped and
    the reason is returned under ``"skipped"``.
    """
    directory = Path(directory)
    metrics = metric_columns(study, runs)
    out: dict = {"design": study.design, "runs": len(runs),
                 "failed": int((runs["status"] != STATUS_OK).sum()), "files": []}
    if study.design in ("sobol", "morris"):
        complete = runs["status"].eq(STATUS_OK).all() and len(metrics) > 0
        if not complete:
            out["skipped"] = "some runs failed or are missing: no sensitivity indices"
        else:
            fn = sobol_indices if study.design == "sobol" else morris_indices
            indices = {m: fn(study, runs, m) for m in metrics
                       if np.isfinite(runs[m].to_numpy(float)).all()}
            out[study.design] = indices
            if study.design == "sobol":
                out["warnings"] = sobol_warnings(study, indices)
            cols = (["S1", "S1_conf", "ST", "ST_conf"] if study.design == "sobol"
                    else ["mu", "mu_star", "sigma", "mu_star_conf"])
            rows = [[m, k, *(v[c] for c in cols)] for m, t in indices.items()
                    for k, v in t.items()]
            out["files"].append(str(_write_csv(directory / f"{study.design}.csv",
                                               ["metric", "input", *cols], rows)))
            if indices:
                png = directory / f"{study.design}.png"
                (sobol_figure(study, indices, png) if study.design == "sobol"
                 else morris_figure(indices, png))
                out["files"].append(str(png))
    elif study.design in ("random", "lhs") and runs["status"].eq(STATUS_OK).any():
        stats = uncertainty(study, runs, metrics)
        out["uncertainty"] = stats
        header = ["metric", "unit", "runs", "failed", "mean", "std",
                  *(f"q{q:g}" for q in QUANTILES), "threshold", "probability"]
        rows = [[m, e["unit"], e["runs"], e["failed"], e["mean"], e["std"],
                 *e["quantiles"].values(),
                 "" if "threshold" not in e else " ".join(map(str, study.thresholds[m])),
                 e.get("threshold", {}).get("probability", "")] for m, e in stats.items()]
        out["files"].append(str(_write_csv(directory / "uncertainty.csv", header, rows)))
        out["files"].append(str(ecdf_figure(study, runs, stats, directory / "ecdf.png")))
    path = directory / "analysis.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(out, indent=2, default=float), encoding="utf-8")
    tmp.replace(path)
    return out
