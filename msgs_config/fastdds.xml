<?xml version="1.0" encoding="UTF-8"?>
<!--
  The Fast DDS profile of every process ros_fdsmc starts (launcher, nodes, containers,
  recorder, player, bench, tests): FASTRTPS_DEFAULT_PROFILES_FILE points here unless the user
  set it (ros_fdsmc/protocol/dds_profile.py). It changes how a reliable writer keeps its readers
  up to date, nothing that decides which endpoints match; docs/graph.md, "DDS profile",
  has the measurements.

  The graph's streams are RELIABLE KEEP_LAST(depth) and their histories are full after
  `depth` samples. Fast DDS then piggybacks a heartbeat on every sample it sends to another
  process, the reader answers each with an ACKNACK, and every sample also restarts the
  writer's nack-suppression timer (0 s by default), which wakes the writer's event thread.
  Per message that is most of what a second process costs the publisher.

  - disable_heartbeat_piggyback: heartbeats only every heartbeatPeriod.
  - heartbeatPeriod 20 ms (default 3 s): a lost sample is still repaired within ~25 ms
    (heartbeat + the reader's 5 ms response delay), while the lockstep protocol keeps it in
    the writer's history (the clock never runs more than `window` samples past what every
    consumer has, and the depth is larger than that).
  - nackSupressionDuration 10 ms: a just-sent sample is not resent on a NACK for 10 ms, and
    the timer stays armed between samples instead of firing after each.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="ros_fdsmc_writer" is_default_profile="true">
    <qos>
      <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
    </qos>
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      <nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
