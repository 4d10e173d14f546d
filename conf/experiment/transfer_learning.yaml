# @package _global_
# Paper §3.5 (Fig. 5): every method on test-data-2 before and after adaptation (DNN: transfer learning
# with HL0-HL2 frozen; the others: retrained on 96,000 + 1,500 points).
# Run: python -m experiments.run -m experiment=transfer_learning
defaults:
  - override /dataset: paper     # transfer.paper adds test-data-2 (test_2) itself
  - override /transfer: paper
train_size: null         # all 96,000 points
tracking:
  experiment_name: transfer_learning
objective: test_2_adapted/mape/mean
hydra:
  sweeper:
    params:
      model: dnn,lm,rg,knn,svm,dt,rfr,etr,abr,br,gbr,xgb
