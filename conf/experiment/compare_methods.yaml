# @package _global_
# Paper §3.3 (Figs. 2-3): the DNN and the eleven classical methods, trained on all of train-data-1,
# tested on test-data-1a/1b. Run: python -m experiments.run -m experiment=compare_methods
defaults:
  - override /transfer: none
train_size: null         # all 96,000 points
tracking:
  experiment_name: compare_methods
hydra:
  sweeper:
    params:
      model: dnn,lm,rg,knn,svm,dt,rfr,etr,abr,br,gbr,xgb
