# @package _global_
# Beyond the paper (issue 13): the surrogate meant to stand in for pMODES, trained on sampling=case_rich with
# at most 48,000 training points and the paper's 10 inputs; logs test_1a|1b|1c/{r,mape}/<output>. The model is
# the best trial of the search hparams_search=dnn (24 TPE trials, 8 random start-up, on validation cases only,
# never a test set; MLflow experiment hparams_dnn, sweep parent 34e3c539, 2026-12-15): 3 x 128 SiLU, learning
# rate 3.8e-3 with the cosine schedule, batch 64, at most 60 epochs with early stopping (patience 8 on the last
# 10 % of the rows), AdamW weight decay 1e-5, ln y; mean validation MAPE 0.415 % (NO 1.19 %). Here as a deep
# ensemble of 3 such networks (their spread: the intervals and the range flag of experiment=out_of_range).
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
model:                     # the search's best trial (see the header), K = 3 members
  n_members: 3
  n_jobs: 2
  hidden_layers: 3
  units: 128
  epochs: 60
  batch_size: 64
  learning_rate: 0.0038
  activation: silu
  lr_schedule: cosine
  weight_decay: 0.00001
  target_transform: log
  early_stopping_patience: 8
  validation_fraction: 0.1
