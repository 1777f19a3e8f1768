# The controller told the slave delay's bounds (s): with delay_min < delay_max the FDSMC/DSMC
# predictor works over the newest-arrival rule (docs/controller.md, uncertain delay). Pair it
# with the relay's delay model, e.g. README's jitter row:
# ros-fdsmc simulate --scenario sync-nominal --controller fdsmc --delay-model uniform \
#   --delay-min 0.01 --delay-max 0.02 --delay-loss 0.05 \
#   --params msgs_config/params/delay-bounds-10-20ms.yaml --json
controller:
  ros__parameters:
    delay_min: 0.010
    delay_max: 0.020
