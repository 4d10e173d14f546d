"""Surrogate estimators: ``classical`` (scikit-learn, XGBoost, LightGBM) and ``dnn`` (Lightning)."""
