# No adaptation: train once, evaluate on the dataset's test sets. Schema: experiments.schemas.TransferConfig.
defaults:
  - /schema/transfer@_here_: base
  - _self_
enabled: false
