# Ablation step 8 (over step 7): the dead-time predictor. Every field now equals the `fdsmc`
# preset (tests/analysis/test_ablation.py checks it), so this run is `--controller fdsmc`.
controller:
  ros__parameters:
    compensation: predictor
    surface: position
    activation_time: 0.0
    K_d: 1.0
    K_p: 30.0
    K_s: 10.0
    lam: 0.1
    switch: sat
    phi: 0.1
