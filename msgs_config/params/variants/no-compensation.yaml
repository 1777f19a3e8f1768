# Over `--controller fdsmc` (or dsmc): no dead-time predictor (docs/controller.md, results table).
controller:
  ros__parameters:
    compensation: none
