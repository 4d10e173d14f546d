"""The paper's figure types drawn from logged MLflow runs (the notebooks call these; they never train).

Every function takes tables from :mod:`experiments.analysis` and returns a matplotlib ``Figure`` whose
footer names the MLflow runs it shows (:func:`runs_footer`), so a saved PNG says where its numbers came
from. Figures of the paper (Aithal & Balaprakash, ISC 2019, §3.3-3.5):

* :func:`scatter_figure` - observed vs predicted per output and test set (Appendix A), units on both axes,
  Pearson r and MAPE in each panel, log axes where an output spans more than two decades.
* :func:`parallel_coordinates` - r and MAPE per method over the five outputs in the paper's order
  (Figs. 2-3), MAPE on a log axis, one colour and marker per model.
* :func:`times_figure` - training time [s] and inference time per configuration [µs] per run, each bar
  labelled with its training size (Fig. 3b, c).
* :func:`training_size_figure` - MAPE [%] against the number of training points (Fig. 4).
* :func:`transfer_figure` - MAPE [%] on test-data-2 before and after adaptation (Fig. 5).
* :func:`out_of_range_figure` - beyond the paper: test-data-2 observed vs predicted with the 90 % intervals and
  the out-of-range points marked, before and after adaptation.
* :func:`placeholder_figure` - nothing logged for this figure: what is missing and the command to run.

Run selection lives in :func:`select_runs` (also used by ``experiments.figures`` to log each figure to
the sweep parents of the runs it shows).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["PAPER_OUTPUTS", "output_label", "output_unit", "order_outputs", "run_label", "runs_footer",
           "select_runs", "scatter_run", "scatter_figure", "parallel_coordinates", "times_figure",
           "training_size_figure", "transfer_figure", "out_of_range_figure", "placeholder_figure", "STYLES"]

# The paper's order of the five outputs (its Figs. 2-5 and Table 3): exhaust temperature, exhaust pressure,
# NO, CO, engine torque.
PAPER_OUTPUTS = ["exhaust_temperature_k", "exhaust_pressure_pa", "no_ppm", "co_ppm", "torque_nm"]

# Unit suffixes of the column names (STYLE 3) -> (label unit, factor to that unit)
_UNITS = {"_k": ("K", 1.0), "_pa": ("kPa", 1e-3), "_kpa": ("kPa", 1.0), "_ppm": ("ppm", 1.0), "_nm": ("N·m", 1.0),
          "_g_per_s": ("g/s", 1.0), "_mg_per_cycle": ("mg/cycle", 1.0), "_mps": ("m/s", 1.0), "_rpm": ("rpm", 1.0),
          "_deg_btdc": ("° BTDC", 1.0), "_kw": ("kW", 1.0)}
_NAMES = {"no": "NO", "co": "CO", "co2": "CO2", "hc": "HC"}

# 12 models + spare: distinct colour (tab20 pairs split) and marker per model
_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
            "#bcbd22", "#17becf", "#000000", "#aec7e8", "#98df8a", "#ffbb78"]
_MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*", "<", ">", "h", "p", "8", "d"]
_MODEL_ORDER = ["dnn", "lm", "rg", "knn", "svm", "dt", "rfr", "etr", "abr", "br", "gbr", "xgb", "lgbm"]
STYLES = {m: (_COLOURS[i], _MARKERS[i]) for i, m in enumerate(_MODEL_ORDER)}


def _style(model: str, index: int):
    return STYLES.get(model, (_COLOURS[index % len(_COLOURS)], _MARKERS[index % len(_MARKERS)]))


def output_unit(output: str) -> tuple[str, float]:
    """``(unit, factor)`` of an output column from its suffix (``exhaust_pressure_pa`` -> ``("kPa", 1e-3)``)."""
    for suffix in sorted(_UNITS, key=len, reverse=True):
        if output.endswith(suffix):
            return _UNITS[suffix]
    return "", 1.0


def output_label(output: str, with_unit: bool = True) -> str:
    """Readable name of an output column: ``no_ppm`` -> ``NO [ppm]``, ``torque_nm`` -> ``torque [N·m]``."""
    unit, _ = output_unit(output)
    stem = output
    for suffix in sorted(_UNITS, key=len, reverse=True):
        if output.endswith(suffix):
            stem = output[: -len(suffix)]
            break
    words = " ".join(_NAMES.get(w, w) for w in stem.split("_"))
    return f"{words} [{unit}]" if with_unit and unit else words


def order_outputs(outputs) -> list[str]:
    """``outputs`` in the paper's order, any others after them (alphabetically)."""
    outputs = list(dict.fromkeys(outputs))
    known = [o for o in PAPER_OUTPUTS if o in outputs]
    return known + sorted(o for o in outputs if o not in known)


def _points(value) -> str:
    try:
        return f"{int(float(value)):,}"
    except (TypeError, ValueError):
        return str(value)


def run_label(row) -> str:
    """``dnn, 48,000 training points, run 1a2b3c4d (maltese)`` for one row of ``analysis.runs``."""
    points = row.get("params.train.n_points") if hasattr(row, "get") else None
    size = _points(points) if points is not None and not pd.isna(points) else str(row.get("train_size"))
    study = row.get("tags.maltese.study") or row.get("experiment_id")
    return f"{row.get('model')}, {size} training points, run {str(row.get('run_id'))[:8]} ({study})"


def runs_footer(fig, frame: pd.DataFrame, what: str = "MLflow runs shown", limit: int = 14) -> None:
    """Write the runs of ``frame`` under the figure (model, size, run id, experiment)."""
    labels = [run_label(r) for _, r in frame.iterrows()]
    more = len(labels) - limit
    labels = labels[:limit] + ([f"... and {more} more"] if more > 0 else [])
    text = f"{what} ({len(frame)}): " + "; ".join(labels)
    fig.text(0.01, -0.01, text, ha="left", va="top", fontsize=7, wrap=True, color="0.25")
    fig.maltese_runs = [str(r) for r in frame.get("run_id", [])]


def select_runs(frame: pd.DataFrame, latest_per: str | None = "model") -> pd.DataFrame:
    """The finished runs of ``frame``; with ``latest_per``, only the latest run per value of that column."""
    if frame.empty:
        return frame
    part = frame[frame.status == "FINISHED"] if "status" in frame else frame
    part = part.sort_values("start_time")
    if latest_per:
        part = part.dropna(subset=[latest_per]).groupby(latest_per, sort=False).tail(1)
    return part.reset_index(drop=True)


def scatter_run(frame: pd.DataFrame, run_id: str | None = None):
    """The run the scatter figure shows: ``run_id`` if given, else the latest DNN run, else the latest run."""
    if frame.empty:
        return None
    if run_id:
        hit = frame[frame.run_id == run_id]
        if hit.empty:
            raise KeyError(f"run {run_id} is not among the finished runs of this store")
        return hit.iloc[-1]
    part = frame.sort_values("start_time")
    dnn = part[part.model == "dnn"]
    return (dnn if not dnn.empty else part).iloc[-1]


def _pearson(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.std() == 0 or b.std() == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def _mape(obs, pred) -> float:
    obs, pred = np.asarray(obs, float), np.asarray(pred, float)
    return float(np.mean(np.abs((obs - pred) / obs)) * 100.0)


def _spans_decades(values, decades: float = 2.0) -> bool:
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    return values.size > 0 and values.min() > 0 and np.log10(values.max() / values.min()) > decades


def _finish_panel(ax, obs, pred, title: str, unit: str, extra: str = "", fontsize: float = 8) -> None:
    """An observed-vs-predicted panel's axes (log where the values span decades), its 1:1 line, and r and MAPE
    (plus ``extra`` lines) in a box."""
    both = np.concatenate([obs, pred])
    both = both[np.isfinite(both)]
    log = _spans_decades(both)
    if log:
        both = both[both > 0]
        ax.set_xscale("log")
        ax.set_yscale("log")
    lo, hi = both.min(), both.max()
    ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.text(0.04, 0.96, f"r = {_pearson(obs, pred):.4f}\nMAPE = {_mape(obs, pred):.2f} %" + extra,
            transform=ax.transAxes, va="top", fontsize=fontsize,
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9})
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(f"observed [{unit}]" if unit else "observed", fontsize=8)
    ax.set_ylabel(f"predicted [{unit}]" if unit else "predicted", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3, which="both" if log else "major")


def scatter_figure(tables: dict, run) -> "object":
    """Observed vs predicted, one row per test set, one column per output (paper order).

    ``tables``: ``{test_set: analysis.predictions(...)}``; ``run``: the row of ``analysis.runs`` they come
    from (its label is the title). Each panel shows r and MAPE [%] computed from the plotted points.
    """
    import matplotlib.pyplot as plt

    first = next(iter(tables.values()))
    outputs = order_outputs(c[len("observed_"):] for c in first.columns if c.startswith("observed_"))
    fig, axes = plt.subplots(len(tables), len(outputs), figsize=(3.1 * len(outputs), 3.0 * len(tables) + 0.4),
                             squeeze=False)
    for i, (test_set, table) in enumerate(tables.items()):
        for j, output in enumerate(outputs):
            ax = axes[i, j]
            unit, factor = output_unit(output)
            obs = table[f"observed_{output}"].to_numpy(float) * factor
            pred = table[f"predicted_{output}"].to_numpy(float) * factor
            ax.scatter(obs, pred, s=3, alpha=0.35, lw=0, color="#1f77b4", rasterized=True)
            _finish_panel(ax, obs, pred, f"{test_set}: {output_label(output, False)}", unit)
    fig.suptitle(f"Observed vs predicted: {run_label(run)}", fontsize=10)
    fig.tight_layout()
    runs_footer(fig, pd.DataFrame([run]), "MLflow run shown")
    return fig


def out_of_range_figure(before: pd.DataFrame, after: pd.DataFrame | None, run, label: str = "test_2"):
    """Observed vs predicted on ``label`` (test-data-2's held-out cases): row 1 before adaptation, with each
    point's 90 % interval (grey bars) and the points flagged out of range (``in_range == 0``, red); row 2 after
    adaptation (``after``, the ``<label>_adapted`` predictions), when logged. r and MAPE of all points, and of
    the unflagged ones, in each panel."""
    import matplotlib.pyplot as plt

    outputs = order_outputs(c[len("observed_"):] for c in before.columns if c.startswith("observed_"))
    rows = [("before adaptation", before)] + ([("after adaptation", after)] if after is not None else [])
    fig, axes = plt.subplots(len(rows), len(outputs), figsize=(3.2 * len(outputs), 3.2 * len(rows) + 0.5),
                             squeeze=False)
    flag_in = before["in_range"].to_numpy().astype(bool) if "in_range" in before else np.ones(len(before), bool)
    for i, (what, table) in enumerate(rows):
        for j, output in enumerate(outputs):
            ax = axes[i, j]
            unit, factor = output_unit(output)
            obs = table[f"observed_{output}"].to_numpy(float) * factor
            pred = table[f"predicted_{output}"].to_numpy(float) * factor
            if i == 0 and f"lower_{output}" in table:
                lo_i = table[f"lower_{output}"].to_numpy(float) * factor
                hi_i = table[f"upper_{output}"].to_numpy(float) * factor
                ax.vlines(obs, lo_i, hi_i, color="0.6", lw=0.4, alpha=0.25, rasterized=True, label="90 % interval")
            ax.scatter(obs[flag_in], pred[flag_in], s=3, lw=0, alpha=0.5, color="#1f77b4", rasterized=True,
                       label="in range")
            if (~flag_in).any():
                ax.scatter(obs[~flag_in], pred[~flag_in], s=4, lw=0, alpha=0.7, color="#d62728", rasterized=True,
                           label="flagged out of range")
            extra = ""
            if flag_in.any() and (~flag_in).any():
                extra = f"\nunflagged: {_mape(obs[flag_in], pred[flag_in]):.2f} %"
            _finish_panel(ax, obs, pred, f"{what}: {output_label(output, False)}", unit, extra, fontsize=7.5)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="upper right", fontsize=8, markerscale=3, framealpha=0.9)
    share = 100.0 * float(np.mean(~flag_in))
    fig.suptitle(f"{label} (outside the training range): {share:.1f} % of points flagged; {run_label(run)}",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.93, 1))
    runs_footer(fig, pd.DataFrame([run]), "MLflow run shown")
    return fig


def _plain_log(ax, axis="y"):
    """Log axis with plain numbers (0.5, 2, 30) instead of powers of ten."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    target = ax.yaxis if axis == "y" else ax.xaxis
    fmt = FuncFormatter(lambda v, _: f"{v:g}")
    target.set_major_formatter(fmt)
    target.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    target.set_minor_formatter(fmt)


def _lines(ax, table: pd.DataFrame, outputs, log: bool, models_style=None):
    x = np.arange(len(outputs))
    for k, (model, row) in enumerate(table.iterrows()):
        colour, marker = _style(str(model).split(" ")[0], k) if models_style is None else models_style(model, k)
        ax.plot(x, row.reindex(outputs).to_numpy(float), color=colour, marker=marker, ms=6, lw=1.3, label=str(model))
    for xi in x:
        ax.axvline(xi, color="0.6", lw=0.8, zorder=0)  # the parallel axes
    ax.set_xticks(x, [output_label(o) for o in outputs], rotation=15, fontsize=8)
    ax.set_xlim(-0.3, len(outputs) - 0.7)
    if log:
        ax.set_yscale("log")
        _plain_log(ax)
    ax.grid(axis="y", alpha=0.3, which="both" if log else "major")


def parallel_coordinates(tidy: pd.DataFrame, runs: pd.DataFrame, test_sets=("test_1a", "test_1b"),
                         title: str = "Method comparison"):
    """Parallel coordinates of Pearson r (linear) and MAPE [%] (log) per model, one column per test set.

    ``tidy``: ``analysis.tidy_metrics`` of ``runs`` (one run per model; the latest wins otherwise).
    """
    import matplotlib.pyplot as plt

    test_sets = [t for t in test_sets if ((tidy.test_set == t)).any()] or sorted(set(tidy.test_set))[:2]
    fig, axes = plt.subplots(2, len(test_sets), figsize=(6.2 * len(test_sets), 7.4), squeeze=False)
    sizes = dict(zip(runs.model, runs.get("params.train.n_points", runs.train_size)))
    handles = None
    for j, test_set in enumerate(test_sets):
        for i, (metric, label, log) in enumerate([("r", "Pearson r [-]", False), ("mape", "MAPE [%] (log)", True)]):
            ax = axes[i, j]
            table = _metric_table(tidy, test_set, metric)
            order = [m for m in _MODEL_ORDER if m in table.index] + sorted(set(table.index) - set(_MODEL_ORDER))
            table = table.reindex(order)
            table.index = [f"{m} ({_points(sizes.get(m))} pts)" for m in table.index]
            _lines(ax, table, order_outputs(table.columns), log)
            ax.set_ylabel(label)
            ax.set_title(f"{test_set}: {'Pearson r' if metric == 'r' else 'MAPE'} per output", fontsize=10)
            handles = ax.get_legend_handles_labels()
    fig.legend(*handles, loc="upper center", ncol=min(7, len(handles[1])), fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 1.0))
    fig.suptitle(title, fontsize=11, y=1.04)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    runs_footer(fig, runs)
    return fig


def _metric_table(tidy, test_set, metric):
    part = tidy[(tidy.test_set == test_set) & (tidy.metric == metric) & ~tidy.output.isin(["mean", "min", "max"])]
    return part.pivot_table(index="model", columns="output", values="value", aggfunc="last")


def times_figure(runs: pd.DataFrame):
    """Training time [s] and inference time per configuration [µs] per run (log axes), bars labelled with sizes."""
    import matplotlib.pyplot as plt

    part = runs.dropna(subset=["metrics.fit_time_s"]).copy()
    order = {m: i for i, m in enumerate(_MODEL_ORDER)}
    part = part.assign(_o=part.model.map(lambda m: order.get(m, 99))).sort_values(["_o", "start_time"])
    labels = [f"{m}\n{_points(n)} pts" for m, n in zip(part.model, part.get("params.train.n_points", part.train_size))]
    colours = [_style(m, k)[0] for k, m in enumerate(part.model)]
    fig, axes = plt.subplots(1, 2, figsize=(max(8.0, 1.0 * len(part) + 5), 4.2))
    specs = [("metrics.fit_time_s", "training time [s]", "Training (train-data-1)", "{:.3g} s"),
             ("metrics.predict_time_us_per_config", "inference time per configuration [µs]",
              "Inference (test-data-1a)", "{:.3g} µs")]
    x = np.arange(len(part))
    for ax, (column, ylabel, title, fmt) in zip(axes, specs):
        values = part[column].astype(float).to_numpy() if column in part else np.full(len(part), np.nan)
        bars = ax.bar(x, values, color=colours)
        for bar, v in zip(bars, values):
            if np.isfinite(v):
                ax.annotate(fmt.format(v), (bar.get_x() + bar.get_width() / 2, v), ha="center", va="bottom",
                            fontsize=7, xytext=(0, 2), textcoords="offset points")
        ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.set_xticks(x, labels, fontsize=7)
        ax.grid(axis="y", alpha=0.3, which="both")
    fig.tight_layout()
    runs_footer(fig, part)
    return fig


def training_size_figure(frame: pd.DataFrame, table_fn, test_sets=("test_1a", "test_1b")):
    """MAPE [%] per output against training points (log-log), one panel per test set.

    ``table_fn(frame, test_set)`` returns the ``n_points`` x output table (``analysis.metric_by_train_points``).
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(test_sets), figsize=(5.8 * len(test_sets), 4.4), squeeze=False, sharey=True)
    for ax, test_set in zip(axes[0], test_sets):
        try:
            table = table_fn(frame, test_set)
        except KeyError:
            ax.text(0.5, 0.5, f"no {test_set} metrics", ha="center", transform=ax.transAxes)
            continue
        for k, output in enumerate(order_outputs(table.columns)):
            ax.plot(table.index, table[output], marker=_MARKERS[k], color=_COLOURS[k], label=output_label(output))
        ax.set_xscale("log")
        ax.set_yscale("log")
        _plain_log(ax)
        ax.set_xticks(table.index, [_points(n) for n in table.index], rotation=30, fontsize=7)
        ax.minorticks_off()
        ax.set_xlabel("training points (first k drive cycles x 1,500 s) [-]")
        ax.set_title(f"{test_set}: MAPE against training-set size", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        if len(table.index) == 1:
            ax.text(0.5, 0.04, "one training size logged: python -m experiments.run -m experiment=training_size",
                    transform=ax.transAxes, ha="center", fontsize=7, color="0.3")
    axes[0, 0].set_ylabel("MAPE [%] (log)")
    axes[0, -1].legend(fontsize=7)
    models = sorted(set(frame.model.dropna()))
    fig.suptitle(f"Training-set size ({', '.join(models)})", fontsize=11)
    fig.tight_layout()
    runs_footer(fig, frame)
    return fig


def transfer_figure(table: pd.DataFrame, runs: pd.DataFrame):
    """MAPE [%] on test-data-2 before (test_2) and after (test_2_adapted) adaptation, per model and output."""
    import matplotlib.pyplot as plt

    outputs = order_outputs(table.output.unique())
    models = [m for m in _MODEL_ORDER if m in set(table.model)] + sorted(set(table.model) - set(_MODEL_ORDER))
    fig, axes = plt.subplots(1, len(outputs), figsize=(3.2 * len(outputs), 4.0), squeeze=False)
    x, width = np.arange(len(models)), 0.4
    for ax, output in zip(axes[0], outputs):
        part = table[table.output == output].set_index("model").reindex(models)
        ax.bar(x - width / 2, part.before.astype(float), width, label="before (trained on train-data-1)",
               color="#d62728")
        ax.bar(x + width / 2, part.after.astype(float), width, label="after adaptation", color="#2ca02c")
        ax.set_xticks(x, models, rotation=45, fontsize=8)
        ax.set_yscale("log")
        _plain_log(ax)
        ax.set_title(output_label(output), fontsize=9)
        ax.grid(axis="y", alpha=0.3, which="both")
    axes[0, 0].set_ylabel("MAPE on test-data-2 [%] (log)")
    axes[0, -1].legend(fontsize=7)
    fig.suptitle("Transfer learning: test-data-2 before and after", fontsize=11)
    fig.tight_layout()
    runs_footer(fig, runs)
    return fig


def placeholder_figure(title: str, message: str, command: str, figsize=(7.0, 2.6)):
    """A figure saying that nothing is logged for ``title`` yet, and the command that logs it."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=figsize)
    ax.text(0.5, 0.62, f"{title}: {message}", ha="center", va="center", wrap=True, fontsize=10)
    ax.text(0.5, 0.3, f"run:  {command}", ha="center", va="center", family="monospace", fontsize=8, wrap=True)
    ax.set_axis_off()
    fig.maltese_placeholder = True
    return fig


def calibration_table_figure(pair, rpm_breakpoints, load_breakpoints, title: str = ""):
    """Heat maps of a calibration-table pair (2, n_rpm, n_load): spark offset [deg] and extra EGR [%], each cell
    annotated, engine speed [rpm] down and ECU load [-] across (the JSON file's row/column order)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.6), constrained_layout=True)
    for ax, values, label, fmt, cmap in ((axes[0], np.asarray(pair[0]), "spark offset [deg, + = advance]", "{:.1f}",
                                          "coolwarm"),
                                         (axes[1], 100.0 * np.asarray(pair[1]), "extra EGR [%]", "{:.1f}", "viridis")):
        im = ax.imshow(values, origin="lower", aspect="auto", cmap=cmap)
        ax.set_xticks(range(len(load_breakpoints)), [f"{v:g}" for v in load_breakpoints])
        ax.set_yticks(range(len(rpm_breakpoints)), [f"{v:g}" for v in rpm_breakpoints])
        ax.set_xlabel("ECU load [-]")
        ax.set_ylabel("engine speed [rpm]")
        for (i, j), v in np.ndenumerate(values):
            ax.text(j, i, fmt.format(v), ha="center", va="center", fontsize=7)
        fig.colorbar(im, ax=ax, label=label)
        ax.set_title(label)
    if title:
        fig.suptitle(title)
    return fig
