"""MaLTESE experiments: Hydra entry points, dataset definitions, MLflow tracking and analysis."""
