# The study's datasets (paper §3.2) and the 10 -> 5 columns the models learn.
train: train-data-1          # 64 LHS cases x 1,500 s = 96,000 points
test:                        # metric prefix -> campaign dataset
  test_1a: test-data-1a      # training commutes, other parameter levels (4 cases)
  test_1b: test-data-1b      # 4 random cases
limit: null                  # simulate only the first N cases of each dataset (smoke runs); part of the cache key
# The column lists mirror pmodes.drive.ML_INPUT_COLUMNS / ML_TARGET_COLUMNS (checked by
# tests/test_experiments_config.py); keep the same order.
inputs:
  - ambient_temperature_k
  - relative_humidity
  - residual_fraction        # "valve timing (internal EGR)": total trapped residual (swept EGR + ECU EGR + clearance gas)
  - compression_ratio
  - ${simulator.timing_column}   # spark_advance_deg_btdc (SI) | injection_timing_deg_btdc (simulator=diesel)
  - gear_ratio
  - fuel_flow_g_per_s
  - air_fuel_ratio
  - inlet_pressure_pa
  - intake_air_mass_mg_per_cycle  # "intake air mass": trapped air per cylinder and cycle (air flow = fuel flow x AFR)
targets:
  - exhaust_temperature_k
  - exhaust_pressure_pa
  - no_ppm
  - co_ppm
  - torque_nm                # gross indicated torque: positive whenever fuelled (every second in the protocol)
