"""Compose the experiment config without ``@hydra.main`` (tests, notebooks, scripts).

``compose_config(["model=rfr", "train_size=48000"])`` returns the same config ``python -m experiments.run``
would build, from the same ``conf/`` (found as in :mod:`experiments.paths`), whatever the working directory.
"""

from __future__ import annotations

from collections.abc import Sequence

from experiments.paths import conf_dir, register_resolvers
from experiments.schemas import register_schemas

__all__ = ["compose_config"]


def compose_config(overrides: Sequence[str] = (), return_hydra_config: bool = False, config_name: str = "config"):
    """The composed ``<config_name>.yaml`` (``config``: experiments.run; ``calibrate``: experiments.calibrate)
    with ``overrides`` (Hydra override syntax)."""
    from hydra import compose, initialize_config_dir

    register_resolvers()
    register_schemas()
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="maltese"):
        return compose(config_name, overrides=list(overrides), return_hydra_config=return_hydra_config)
