# Ablation step 3 (over step 2): the law active from t = 0 instead of PD until 0.1 s.
controller:
  ros__parameters:
    compensation: none
    surface: position
    activation_time: 0.0
