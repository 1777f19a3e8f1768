# Parameters of every node of the master-slave graph; the reference simulation reads the same
# file. ROS 2 layout: node name -> ros__parameters. Times in s, lengths in m, masses in kg,
# damping in N*m*s/rad, gains in SI units.
/**:
  ros__parameters:
    use_sim_time: true
    control_period: 0.001       # s; controller sample and torque hold (zero-order hold)
    reference_amplitude: 0.7853981633974483   # rad; theta_d(t) = A sin(omega t), A = pi/4
    reference_omega: 1.5707963267948966       # rad/s; omega = 0.5 pi (period 4 s)

master:                         # master robot simulator (Eq. 17-22, nominal)
  ros__parameters:
    preset: nominal
    substeps: 1                 # RK4 steps per control period

relay_master:                   # the master's dead time
  ros__parameters:
    dead_time: 0.005

master_pd:                      # the master's own PD on theta_d (Fig. 1b)
  ros__parameters:
    K_p: 4.0
    K_d: 4.0

slave:                          # slave robot simulator
  ros__parameters:
    preset: nominal             # nominal | uncertain (Eq. 26)
    substeps: 1

relay_slave:                    # the slave's dead time (nominal) and delay model
  ros__parameters:
    dead_time: 0.015
    delay_model: fixed          # fixed | uniform | trace (docs/semantics.md, uncertain delay)
    delay_min: -1.0             # s, whole periods; -1 = dead_time
    delay_max: -1.0             # s, whole periods; -1 = dead_time
    delay_loss: 0.0             # probability in [0, 1) that a command is lost
    delay_trace: ""             # trace CSV (header delay_s; rows: delay in s or lost)
    delay_seed: 0               # numpy.random.default_rng seed of delays, then losses
