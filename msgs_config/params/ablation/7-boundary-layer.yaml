# Ablation step 7 (over step 6): boundary layer sat(S / phi), phi = 0.1, instead of sgn(S).
# With the predictor added (step 8) this is the `fdsmc` preset.
controller:
  ros__parameters:
    compensation: none
    surface: position
    activation_time: 0.0
    K_d: 1.0
    K_p: 30.0
    K_s: 10.0
    lam: 0.1
    switch: sat
    phi: 0.1
