# Over `--controller fdsmc`: the paper's surface S = K_p de + K_d D^lam de + K_f D^(lam+1) de
# with the project's gains, boundary layer and predictor (docs/controller.md, results table).
controller:
  ros__parameters:
    surface: paper
