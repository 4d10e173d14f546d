"""MaLTESE surrogate models: one sklearn-style interface for the DNN and the classical regressors.

No hydra, no mlflow. Importing this package is light (numpy and the registry); torch, Lightning and the
model libraries load when a model module is imported.

* ``surrogate.models.dnn.DNNRegressor`` - the paper's DNN (Lightning), with ``fit_transfer``.
* ``surrogate.models.classical.*`` - the eleven classical regressors (+ LightGBM).
* ``surrogate.registry`` - short names (``dnn``, ``lm``, ... ``lgbm``) -> classes.
* ``surrogate.scaling``, ``surrogate.metrics``, ``surrogate.timing``, ``surrogate.validation``,
  ``surrogate.synthetic``.
"""

from surrogate.registry import MODEL_NAMES, MODEL_PATHS, PAPER_MODEL_NAMES, make_model, model_class

__all__ = ["MODEL_NAMES", "MODEL_PATHS", "PAPER_MODEL_NAMES", "make_model", "model_class"]
__version__ = "0.1.0"
