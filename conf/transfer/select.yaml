# Beyond the paper (experiments.adaptation): adapt to test-data-2 with its first case (1,500 s of one drive
# cycle) by every variant below, each logged as test_2_adapted_<variant>/...; the one with the lowest mean
# MAPE on the cycle's last 300 s (holdout_fraction, never trained on; early stopping watches it too) is
# test_2_adapted. The held-out test-data-2 cases choose nothing. The first four variants were fixed before any
# run; retrain and retrain_weighted were added after the first run had been seen (docs/experiments.md).
# Schema: experiments.schemas.TransferConfig.
defaults:
  - /schema/transfer@_here_: base
  - _self_
enabled: true
dataset: test-data-2
name: test_2
adapt_cases: 1
method: select
holdout_fraction: 0.2      # the last 20 % of the adaptation cycle: 300 s, one contiguous stretch of the drive
variants:
  paper:                   # the paper's method: HL0-HL2 frozen, 50 epochs, the model's rate and batch size
    method: finetune
    freeze: [HL0, HL1, HL2]
    epochs: 50
  last_layers:             # only the last hidden layer and the output layer move
    method: finetune
    freeze: [HL0, HL1, HL2]
    epochs: 200
    batch_size: 32
    learning_rate: 0.001
    early_stopping_patience: 20
  all_low_rate:            # every layer, a tenth of the rate, early stopping
    method: finetune
    freeze: []
    epochs: 200
    batch_size: 32
    learning_rate: 0.0001
    early_stopping_patience: 20
  l2sp:                    # every layer, anchored to the pretrained weights (L2-SP), early stopping
    method: finetune
    freeze: []
    epochs: 200
    batch_size: 32
    learning_rate: 0.0001
    anchor_strength: 0.0001
    early_stopping_patience: 20
  retrain:                 # the paper's method for models without fit_transfer: a fresh model on the
    method: retrain        # training points + the adaptation points (here its first 1,200 s)
  retrain_weighted:        # the same, the adaptation rows repeated 10 times
    method: retrain
    adapt_weight: 10
