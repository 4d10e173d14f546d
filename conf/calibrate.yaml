# Root config of the calibration app: python -m experiments.calibrate [cycle=udds] [nox_limit_fraction=0.8] ...
# (docs/design.md §4: spark/EGR tables under a cycle NO limit, re-simulated with pMODES' torque-based ECU).
# Shares the paths, simulator, vehicle and tracking groups with python -m experiments.run (conf/config.yaml).
# The job: base run, uniform-retard baseline, calibration surrogate (campaign + per-second model, cached under
# paths.data_dir), SLSQP on the surrogate's cycle totals, re-simulation (src/experiments/calibration.py).
defaults:
  - paths: default
  - simulator: pmodes
  - vehicle: default
  - tracking: local
  - calibrate: default   # campaign, surrogate, bounds and optimiser (conf/calibrate/)
  - _self_                 # last: the keys below override the groups' values

cycle: udds                # a bundled cycle or commute name (pmodes.vehicle.load_cycle)
nox_limit_fraction: 0.8    # cycle NO limit as a fraction of the base calibration's cycle NO [-], in (0, 1]
nox_limit_g_per_km: null   # or a cycle NO limit in g/km (x the cycle distance); set, it replaces the fraction
baseline:
  tolerance_deg: 0.25      # bisection bracket width of the uniform spark retard [deg]
simulator:
  # the calibration drives with pmodes drive's validated defaults (deceleration fuel cut-off), not the paper's
  # every-second-fuelled campaign protocol; simulator.duration_s (first seconds only) makes smoke runs
  fuelling_protocol: validated
tracking:
  experiment_name: calibrate

hydra:
  job:
    chdir: false           # never change the working directory; every path comes from `paths`
  run:
    dir: ${paths.output_dir}/calibrate/${now:%Y-%m-%d_%H-%M-%S-%f}
  sweep:
    dir: ${paths.output_dir}/calibrate-multirun/${now:%Y-%m-%d_%H-%M-%S-%f}
    subdir: ${hydra.job.num}
