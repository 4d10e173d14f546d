"""Entry point: ``python -m experiments.calibrate [overrides]``; all the work is in
:func:`experiments.calibration.run`.

Examples::

    python -m experiments.calibrate cycle=udds nox_limit_fraction=0.8
    python -m experiments.calibrate cycle=hwfet vehicle.vehicle_id=<id> simulator.duration_s=300

The config is ``conf/calibrate.yaml`` (paths, simulator, vehicle and tracking groups shared with
``python -m experiments.run``), found from the package, not the working directory (:mod:`experiments.paths`).
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig, open_dict

from experiments.calibration import run
from experiments.paths import conf_dir, register_resolvers
from experiments.schemas import register_schemas

__all__ = ["main", "run"]

register_resolvers()
register_schemas()


def _with_job_context(cfg: DictConfig) -> DictConfig:
    """The user's overrides (the run's params) and the job's output directory as a tag."""
    from hydra.core.hydra_config import HydraConfig

    hc = HydraConfig.get()
    with open_dict(cfg):
        cfg.tracking.overrides = list(hc.overrides.task)
        cfg.tracking.tags = {**(cfg.tracking.tags or {}), "maltese.output_dir": hc.runtime.output_dir,
                             "maltese.overrides": " ".join(hc.overrides.task)[:5000]}
    return cfg


@hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="calibrate")
def main(cfg: DictConfig) -> float:
    try:
        return run(_with_job_context(cfg))
    except ValueError as exc:  # bad input (a refused value names itself): one line, no traceback
        print(f"error: {exc}", file=sys.stderr, flush=True)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
