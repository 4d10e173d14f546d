"""Figures of the accuracy study beyond the paper (issue 13), drawn from the tables of
:mod:`experiments.analysis`; for the figure notebooks (they call these and save with
:func:`experiments.analysis.save_figure`). Nothing here queries MLflow, trains or simulates.

* :func:`plot_per_case_mape` - the per-case MAPE spread: for every output, the MAPE of each test case
  alone (:func:`experiments.analysis.per_case_mape`), one strip per test set, with its median and the pooled
  MAPE the run logged.
* :func:`plot_training_size_by_design` - MAPE against training points, one curve per training design
  (:func:`experiments.analysis.metric_by_train_points_by_design`), the paper's 48,000-point anchor marked.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_per_case_mape", "plot_training_size_by_design"]


def plot_per_case_mape(tables: dict, title: str | None = None, pooled: dict | None = None):
    """Strip plot of per-case MAPE [%]: ``tables = {test_set: per_case_mape(...)}``; returns the figure.

    ``pooled = {test_set: {output: mape}}`` (optional) marks the MAPE over all points of the test set.
    Log y axis: per-case errors span decades.
    """
    import matplotlib.pyplot as plt

    from experiments.plots import order_outputs, output_label

    outputs = order_outputs({o for t in tables.values() for o in t["output"].unique()})
    fig, axes = plt.subplots(1, max(len(outputs), 1), figsize=(2.6 * max(len(outputs), 1), 3.2), squeeze=False)
    rng = np.random.default_rng(0)  # jitter only
    for ax, output in zip(axes[0], outputs):
        for k, (test_set, table) in enumerate(tables.items()):
            values = table.loc[table["output"] == output, "mape"].to_numpy()
            if values.size == 0:
                continue
            x = k + rng.uniform(-0.15, 0.15, values.size)
            ax.scatter(x, np.maximum(values, 1e-3), s=10, alpha=0.7, label=None)
            ax.hlines(np.median(values), k - 0.3, k + 0.3, colors="k", linewidth=1.5)
            if pooled and output in pooled.get(test_set, {}):
                ax.hlines(pooled[test_set][output], k - 0.3, k + 0.3, colors="r", linestyles="--", linewidth=1)
        ax.set_xticks(range(len(tables)), [f"{t}\n({tables[t]['case_id'].nunique()})" for t in tables],
                      fontsize=7)
        ax.set_yscale("log")
        ax.set_title(output_label(output, False), fontsize=8)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    axes[0][0].set_ylabel("MAPE of one case [%]")
    fig.suptitle(title or "per-case MAPE (black: median over cases; red dashed: pooled)", fontsize=9)
    fig.tight_layout()
    return fig


def plot_training_size_by_design(curves: dict, test_set: str = "test_1a", anchor_points: int = 48_000):
    """MAPE [%] against training points, one line per design and output: ``curves`` as returned by
    ``metric_by_train_points_by_design``; one panel per output; returns the figure."""
    import matplotlib.pyplot as plt

    from experiments.plots import order_outputs, output_label

    outputs = order_outputs({c for table in curves.values() for c in table.columns})
    fig, axes = plt.subplots(1, max(len(outputs), 1), figsize=(2.6 * max(len(outputs), 1), 3.0), squeeze=False)
    for ax, output in zip(axes[0], outputs):
        for design, table in curves.items():
            if output in table:
                ax.plot(table.index, table[output], marker="o", markersize=3, label=design)
        ax.axvline(anchor_points, color="grey", linestyle=":", linewidth=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(output_label(output, False), fontsize=8)
        ax.set_xlabel("training points [-]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel(f"{test_set} MAPE [%]")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    return fig
