"""MaLTESE surrogate models: one sklearn-style interface for the DNN and the classical regressors. No hydra, no mlflow."""
