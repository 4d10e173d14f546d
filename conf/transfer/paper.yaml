# Paper §3.5, per model: freeze_hl0_2 for the DNN (it has fit_transfer), retrain_scratch for the others
# (method auto). Adapt to test-data-2 with its first case (1,500 points); evaluate on its other cases.
# DNN: fit_transfer with HL0-HL2 frozen (HL3-HL5 and the output layer retrained); models without
# fit_transfer: retrained from scratch on the training points + the adaptation points.
defaults:
  - /schema/transfer@_here_: base
  - _self_
enabled: true
dataset: test-data-2
name: test_2             # metrics test_2/... (before) and test_2_adapted/... (after), on the held-out cases
adapt_cases: 1
method: auto             # auto | finetune (needs fit_transfer) | retrain
freeze: [HL0, HL1, HL2]
epochs: null             # null = the model's own (paper: 50)
batch_size: null
learning_rate: null
