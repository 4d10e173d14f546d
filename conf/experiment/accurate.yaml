# @package _global_
# Beyond the paper (issue 13): the surrogate meant to stand in for pMODES, trained on sampling=case_rich with
# at most 48,000 training points and the paper's 10 inputs; logs test_1a|1b|1c/{r,mape}/<output>.
# The model, chosen on validation cases only (never a test set):
# 1. the search hparams_search=dnn (24 TPE trials, 8 random start-up; MLflow experiment hparams_dnn, sweep
#    parent 34e3c539, 2026-12-15) found the recipe: SiLU, learning rate 3.8e-3 with the cosine schedule,
#    batch 64, at most 60 epochs with early stopping (patience 8 on the last 10 % of the rows), AdamW weight
#    decay 1e-5, ln y; its best network was 3 x 128 (mean validation MAPE 0.415 %, one network);
# 2. a cost-aware choice of the ensemble's size (MLflow experiment accurate_cost_aware: that recipe as a
#    3-member ensemble, 20 % of the training cases held out whole, validation.only=true): the most accurate
#    architecture whose batched inference with the members' spread (benchmarks/ensemble_inference.py) is at
#    most 1 us per configuration on this 2-core machine (2 torch threads, median of 3 alternated rounds).
#    Mean validation MAPE [%] / us per configuration (2 threads; 1 thread): 3 x 128 0.390 / 2.06 (3.01);
#    3 x 64 0.434 / 1.005 (1.33); 3 x 48 0.498 / 0.83 (1.20); 2 x 64 0.566 / 0.80 (1.07);
#    3 x 32 0.619 / 0.48 (0.73); 2 x 48 0.651 / 0.64 (0.76). Chosen: 3 x 48. After in-place activations
#    and a float32 spread: 0.66 us (2 threads), 0.87 us (1 thread), medians of 3 rounds, 2026-12-15.
# Its spread gives the intervals and the range flag of experiment=out_of_range.
# Run: python -m experiments.run experiment=accurate  (from an empty data folder: simulation included,
# sized to finish within 30 minutes on 2 cores; see docs/experiments.md)
defaults:
  - override /sampling: case_rich
  - override /dataset: paper
  - override /model: dnn_ensemble
  - override /transfer: none
train_size: null           # every drawn row: n_cases x seconds_per_case <= 48,000
sampling:
  n_cases: 1024            # the whole space-filling design of campaign.toml
  seconds_per_case: 46     # 1,024 x 46 = 47,104 training points
tracking:
  experiment_name: accurate
objective: test_1c/mape/mean
model:                     # the search's recipe at the cost-aware size (see the header), K = 3 members
  n_members: 3
  n_jobs: 2
  hidden_layers: 3
  units: 48
  epochs: 60
  batch_size: 64
  learning_rate: 0.0038
  activation: silu
  lr_schedule: cosine
  weight_decay: 0.00001
  target_transform: log
  early_stopping_patience: 8
  validation_fraction: 0.1
