# @package _global_
# Hyper-parameter search of the DNN with Hydra's Optuna sweeper (TPE), beyond the paper (issue 13).
# Run: python -m experiments.run hparams_search=dnn [hydra.sweeper.n_trials=N]
# Objective: the mean MAPE over the five outputs on validation *cases* (validation.fraction of the training
# cases, held out whole, seed.validation); validation.only: no test set is built or evaluated, so nothing is
# chosen on them. One MLflow parent run (the sweep, experiments.tracking.MLflowSweepCallback) with one child
# run per trial; optimization_results.yaml in the sweep directory holds the best trial.
defaults:
  - override /sampling: case_rich
  - override /model: dnn
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

objective: val/mape/mean
sampling:
  seconds_per_case: 46     # as experiment=accurate: the search tunes the model at the size it will train at
validation:
  fraction: 0.2            # of the training cases
  only: true
tracking:
  experiment_name: hparams_dnn
model:
  early_stopping_patience: 8   # every trial stops early on its own held-out rows (the last 10 %)
  validation_fraction: 0.1
  num_threads: 1

hydra:
  mode: MULTIRUN
  sweeper:
    direction: minimize
    study_name: dnn
    storage: null
    n_trials: 24             # the search budget (trials); each trial is one MLflow child run
    n_jobs: 1                # trials per batch (the launcher runs them)
    sampler:
      seed: 20190417
      n_startup_trials: 8    # random trials before TPE
    params:
      model.hidden_layers: choice(2, 3, 4, 5)
      model.units: choice(16, 32, 64, 128)
      model.activation: choice(relu, tanh, silu)
      model.learning_rate: tag(log, interval(0.0003, 0.01))
      model.lr_schedule: choice(constant, cosine)
      model.batch_size: choice(64, 128, 256)     # 32 costs 1.2 s per epoch at 38k rows x 128 units (2 cores)
      model.epochs: choice(30, 60, 100)          # the maximum; early stopping may end a trial sooner
      model.weight_decay: choice(0.0, 0.00001, 0.0001, 0.001)
      # the 24-trial search behind experiment=accurate ran with ln y fixed (model.target_transform=log), as the
      # first search had found every trial on y at NO 150-650 % on the validation cases
      model.target_transform: choice(none, log)
