# Ablation step 6 (over step 5): fractional order lam 0.7 -> 0.1.
controller:
  ros__parameters:
    compensation: none
    surface: position
    activation_time: 0.0
    K_d: 1.0
    K_p: 30.0
    K_s: 10.0
    lam: 0.1
