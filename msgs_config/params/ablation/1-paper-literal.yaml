# Ablation step 1: the paper's law read literally (Eq. 24-25), over `--controller paper`:
# surface S = K_p de + K_d D^lam de + K_f D^(lam+1) de, K_s = 1, K_p = 2, K_d = 10, K_f = 0.1,
# lam = 0.7, sgn, PD until 0.1 s, and no dead-time compensation (the paper has none).
# ros-fdsmc simulate --controller paper --params msgs_config/params/ablation/1-paper-literal.yaml
controller:
  ros__parameters:
    compensation: none
