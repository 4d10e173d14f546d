"""The pMODES campaign: 16 commutes x 5^6 swept-parameter levels = 250,000 drive-cycle cases (docs/design.md §3.4).

Public API
    :func:`build_dataset` (simulate a dataset, resuming, and merge it into ``DIR/NAME.h5``),
    :func:`read_dataset`, :func:`list_datasets`, :func:`dataset_cases`, :func:`case_from_id`,
    :func:`case_id_of`, :func:`select`, :func:`estimate_campaign`, :func:`simulate_case`, :func:`load_config`,
    :class:`Case`, :class:`CaseOptions`, :class:`Grid`; :func:`parameter_names` (the swept parameters of an
    engine: ``"si"`` or ``"diesel"``, chosen by ``engine`` in the configuration or ``load_config(..., engine=)``).

Importing this package imports neither the drive simulator nor mpi4py; both load when first needed.
"""

from pmodes.campaign.cases import CaseOptions, simulate_case, unit_of
from pmodes.campaign.config import (
    DIESEL_PARAMETERS,
    ENGINES,
    PARAMETERS,
    PHYSICAL_BOUNDS,
    CampaignConfigError,
    load_config,
    parameter_names,
)
from pmodes.campaign.design import (
    Case,
    Grid,
    Selection,
    UnknownDatasetError,
    case_from_id,
    case_id_of,
    dataset_cases,
    list_datasets,
    select,
)
from pmodes.campaign.executors import EXECUTORS
from pmodes.campaign.runner import CampaignError, build_dataset, estimate_campaign, run_cases
from pmodes.campaign.store import (
    FORMAT_VERSION,
    DatasetFileError,
    ShardError,
    StoreError,
    read_dataset,
    verify_dataset,
)

__all__ = [
    "Case", "CaseOptions", "CampaignConfigError", "CampaignError", "DIESEL_PARAMETERS", "ENGINES", "EXECUTORS",
    "FORMAT_VERSION", "DatasetFileError", "Grid", "ShardError", "verify_dataset",
    "PARAMETERS", "PHYSICAL_BOUNDS", "Selection", "StoreError", "UnknownDatasetError", "build_dataset",
    "case_from_id", "case_id_of", "dataset_cases", "estimate_campaign", "list_datasets", "load_config",
    "parameter_names", "read_dataset", "run_cases", "select", "simulate_case", "unit_of",
]
