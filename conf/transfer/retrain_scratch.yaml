# Paper §3.5 (c): a fresh model of the same configuration trained from scratch on the training points plus
# test-data-2's first case (96,000 + 1,500 points); evaluated on test-data-2's other cases.
# Schema: experiments.schemas.TransferConfig.
defaults:
  - /schema/transfer@_here_: base
  - _self_
enabled: true
dataset: test-data-2
name: test_2
adapt_cases: 1
method: retrain
