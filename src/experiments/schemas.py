"""Typed schemas of the structured config groups (``simulator``, ``sampling``, ``transfer``).

Each schema is stored in Hydra's ConfigStore under ``schema/<group>`` and pulled into the YAML options by
their defaults list (``- /schema/simulator@_here_: base``), so a misspelt key or a value of the wrong
type fails at composition, before any simulation or training. The runner turns these nodes into the
campaign's and the surrogate's own parameters at the boundary (``experiments.data``, ``experiments.pipeline``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

__all__ = ["SimulatorConfig", "SamplingConfig", "TransferConfig", "register_schemas"]


@dataclass
class SimulatorConfig:
    engine: str = "si"  # si (gasoline, spark ignition) | diesel (compression ignition; pmodes.campaign ENGINES)
    executor: str = "process"  # serial | process | mpi (pmodes.campaign.EXECUTORS)
    workers: Optional[int] = None  # worker processes; None = the available cores
    simulate_fn: Optional[str] = None  # "module:function"; None = pmodes.campaign.simulate_case (pmodes.drive)
    duration_s: Optional[int] = None  # first seconds of each commute only (smoke runs); None = all 1,500 s
    fuelling_protocol: str = "paper"  # paper: every second fuelled; validated: pmodes.drive defaults (fuel cut-off)
    quiet: bool = False  # log lines instead of a progress bar


@dataclass
class SamplingConfig:
    seed: Optional[int] = None  # campaign root seed; None = campaign.toml's
    levels: Optional[dict] = None  # {parameter: [levels]} over campaign.toml's; None = its levels
    commutes: Optional[list] = None  # commute names; None = all 16
    # Beyond the paper (sampling=case_rich). The keys above are campaign configuration; these are not.
    design: Optional[str] = None  # campaign dataset the training rows come from; None = dataset.train
    n_cases: Optional[int] = None  # cases of that design (its datasets.<design>.n_cases); None = campaign.toml's
    seconds_per_case: Optional[int] = None  # training rows drawn from each (whole) case; None = every second
    seconds_draw: str = "stride"  # stride: every (n/s)-th second from a random start | random: s random seconds


@dataclass
class TransferConfig:
    enabled: bool = False
    dataset: str = "test-data-2"  # campaign dataset outside the training range
    name: str = "test_2"  # metric prefix: <name>/... before adapting, <name>_adapted/... after
    adapt_cases: int = 1  # first cases (1 x 1,500 points) used to adapt; the others are held out
    method: str = "auto"  # auto: fit_transfer when the model has it, else retrain | finetune | retrain
    freeze: list = field(default_factory=lambda: ["HL0", "HL1", "HL2"])
    epochs: Optional[int] = None  # None = the model's own
    batch_size: Optional[int] = None
    learning_rate: Optional[float] = None
    # Beyond the paper (experiments.adaptation): L2-SP toward the pretrained weights, early stopping on the
    # held-out last stretch of the adaptation cycle, and method=select over named variants chosen on that stretch
    anchor_strength: float = 0.0
    early_stopping_patience: Optional[int] = None
    adapt_weight: Optional[int] = None  # retrain: repeats of the adaptation rows (None = 1, the paper's)
    holdout_fraction: Optional[float] = None  # last share of each adaptation case's seconds, never trained on
    variants: Optional[dict] = None  # method=select: {name: {method, freeze, epochs, ...}}


def register_schemas() -> None:
    """Store the schemas in Hydra's ConfigStore (idempotent)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(group="schema/simulator", name="base", node=SimulatorConfig)
    cs.store(group="schema/sampling", name="base", node=SamplingConfig)
    cs.store(group="schema/transfer", name="base", node=TransferConfig)


