"""pMODES: a parallel, physics-based, reduced-order multi-fuel engine and vehicle simulator.

Importing pmodes is cheap and side-effect free: it never initialises MPI and never imports hydra or mlflow.
"""

__version__ = "0.1.0"
