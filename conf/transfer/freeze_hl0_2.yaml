# Paper §3.5 (b): the DNN trained on train-data-1 keeps HL0-HL2 frozen (bit-identical) and retrains HL3-HL5 and
# the output layer on test-data-2's first case (1,500 points); evaluated on its other cases. Needs a model with
# fit_transfer (the DNN). Schema: experiments.schemas.TransferConfig.
defaults:
  - /schema/transfer@_here_: base
  - _self_
enabled: true
dataset: test-data-2
name: test_2             # metrics test_2/... (before) and test_2_adapted/... (after), on the held-out cases
adapt_cases: 1
method: finetune
freeze: [HL0, HL1, HL2]
epochs: null             # null = the model's own (paper: 50)
batch_size: null
learning_rate: null
