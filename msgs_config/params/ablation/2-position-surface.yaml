# Ablation step 2 (over step 1): a position term in the surface,
# S = K_p e + K_d D^lam de + K_f D^lam dde (the gains stay the paper's).
controller:
  ros__parameters:
    compensation: none
    surface: position
