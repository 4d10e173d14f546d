# The calibration surrogate and the table optimiser of python -m experiments.calibrate
# (src/experiments/calibration.py; docs/experiments.md "Calibration under a NO limit").
campaign:
  n_cases: 128                     # closed-mode drives of the cycle, one smooth table pair each (Latin hypercube)
  seed: 17                         # root seed: design, case split and model (SeedSequence.spawn)
  spark_offset_deg: [-10.0, 6.0]   # design range of the spark-offset table [deg, + = advance]
  egr_fraction: [0.0, 0.15]        # design range of the extra-EGR table [-] (>= 0: the ECU map is 0 at u = 0)
surrogate:
  validation_fraction: 0.1         # share of the cases held out for early stopping [-]
  test_fraction: 0.1               # share of the cases held out for the reported accuracy [-]
  model:                           # per-second fuel, NO, CO [g/s] and exhaust temperature [K]
    _target_: surrogate.models.dnn.DNNRegressor
    hidden_layers: 3
    units: 64
    activation: silu               # smooth: the optimiser's gradients come from autograd
    epochs: 40
    batch_size: 256
    learning_rate: 0.003
    lr_schedule: cosine
    target_transform: none         # absolute errors: the cycle totals are made by the high-flow seconds (log: held-out
                                   # NO totals 0.55 %, and the optimiser found its errors at high load; none: 0.33 %)
    early_stopping_patience: 8
    num_threads: 1                 # the 2 shared cores
    backend: autograd
bounds:                            # the optimiser's box and smoothness (within the campaign's design ranges)
  spark_offset_deg: [-10.0, 6.0]   # [deg]
  egr_fraction: [0.0, 0.15]        # [-]
  spark_step_deg: 3.0              # largest difference between neighbouring cells [deg]
  egr_step: 0.03                   # largest difference between neighbouring cells [-]
start_tables: null                 # a calibration-table JSON file to start the optimiser from (null: the uniform
                                   # retard's tables); on the default 8 x 8 breakpoints, cells within calibrate.bounds
optimiser:
  max_iterations: 200              # SLSQP iterations
  tolerance: 1.0e-7                # SLSQP ftol on the fuel / base fuel
  bias_correction: true            # NO over the limit once re-simulated: scale by simulated/predicted, re-optimise once
