# Topics of the master-slave node graph (ros_fdsmc.nodes); see docs/graph.md.
# The source of truth is ros_fdsmc/protocol/topology.py (TOPICS, DEFAULT_WINDOW,
# DEFAULT_CLOCK_STRIDE); tests/nodes/test_topology.py checks that this file agrees with it.
# QoS names: stream = RELIABLE, KEEP_LAST(depth), TRANSIENT_LOCAL with
#   depth = window + 2 * max_delay_steps + 9 (window = 64, max_delay_steps = 15 -> 103);
# latest = RELIABLE, KEEP_LAST(1), TRANSIENT_LOCAL (monotone values: only the newest matters).
# Float64MultiArray payloads are [k, values...]: k = sample index (t_k = k h), and
# layout.dim[0].label lists the columns, size = stride = number of elements.
defaults: {window: 64, clock_stride: 10}
qos:
  stream: {reliability: reliable, history: keep_last, depth: "window + 2*max_delay + 9", durability: transient_local}
  latest: {reliability: reliable, history: keep_last, depth: 1, durability: transient_local}
topics:
  /clock:
    type: rosgraph_msgs/msg/Clock
    qos: latest
    publisher: clock
    subscribers: [every node (sim time, best effort), master, slave (progress acknowledgement)]
    content: newest t_k that every robot (and every ack_topics consumer) has published
  /master/joint_states:
    type: sensor_msgs/msg/JointState
    qos: stream
    publisher: master
    subscribers: [master_pd, controller, clock]
    content: "stamp = k*h (integer ns); name [joint1, joint2]; position rad; velocity rad/s; effort = torque applied over [t_(k-1), t_k) N*m"
  /slave/joint_states:
    type: sensor_msgs/msg/JointState
    qos: stream
    publisher: slave
    subscribers: [controller, clock]
    content: as /master/joint_states
  /master/tau_cmd:
    type: std_msgs/msg/Float64MultiArray
    qos: stream
    publisher: master_pd
    subscribers: [relay_master]
    content: "[k, tau1, tau2] master PD command of sample k, N*m (label k,tau1,tau2)"
  /master/tau_applied:
    type: std_msgs/msg/Float64MultiArray
    qos: stream
    publisher: relay_master
    subscribers: [master]
    content: "[k, tau1, tau2] torque held at the joints over [t_k, t_(k+1)) = command of k - d"
  /slave/tau_cmd:
    type: std_msgs/msg/Float64MultiArray
    qos: stream
    publisher: controller
    subscribers: [relay_slave]
    content: "[k, tau1, tau2] slave controller command of sample k, N*m"
  /slave/tau_applied:
    type: std_msgs/msg/Float64MultiArray
    qos: stream
    publisher: relay_slave
    subscribers: [slave]
    content: "[k, tau1, tau2] as /master/tau_applied (d = 0 for at-actuator)"
  /controller/diagnostics:
    type: std_msgs/msg/Float64MultiArray
    qos: stream
    publisher: controller
    subscribers: []
    content: "[k, diagnostics...] labels = controller.diagnostic_labels (e.g. surface1, surface2); only if the controller has diagnostics"
  /<node>/rejected:
    type: std_msgs/msg/UInt64
    qos: latest
    publisher: every node
    subscribers: []
    content: running count of rejected input messages (published on each rejection)
