# Ridge regression (Ridge), one model per output (MultiOutputRegressor), library defaults as in the paper.
_target_: surrogate.models.classical.Ridge
params: null             # hyperparameters of the base estimator; null = library defaults (the paper's setting)
random_state: ???        # filled at run time from the root seed (ignored by models without randomness)
n_jobs: null             # parallel jobs (see surrogate.models.classical); null = the library's default
target_transform: none    # none (the paper: scale y) | log (scale ln y: squared error ~ relative error; beyond the paper)
