# The campaign design of the paper (pmodes/data/campaign.toml): 16 commutes x 5^6 levels, LHS train-data-1.
# Schema: experiments.schemas.SamplingConfig. Any entry here is merged over campaign.toml.
defaults:
  - /schema/sampling@_here_: base
  - _self_
seed: null             # campaign root seed; null = campaign.toml's (20190417)
levels: null           # {parameter: [increasing levels]}; null = campaign.toml's
commutes: null         # commute names; null = all 16 of pmodes.vehicle.COMMUTE_NAMES
