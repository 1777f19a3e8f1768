# Ablation step 5 (over step 4): K_p 2 -> 30 and K_s 1 -> 10 (K_p/K_f = 300, K_s/K_f = 100).
controller:
  ros__parameters:
    compensation: none
    surface: position
    activation_time: 0.0
    K_d: 1.0
    K_p: 30.0
    K_s: 10.0
