# Ablation step 4 (over step 3): K_d 10 -> 1, so the dde-loop gain (K_d/K_f) L through the
# 15 ms dead time drops from 1.5 to 0.15.
controller:
  ros__parameters:
    compensation: none
    surface: position
    activation_time: 0.0
    K_d: 1.0
