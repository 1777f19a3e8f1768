<?xml version="1.0" encoding="UTF-8"?>
<!--
  The Fast DDS profile of every process ros_fdsmc starts while discovery is LOCALHOST (the
  default) and there are no static peers: fastdds.xml's writer settings (the same element for
  element, tests/nodes/test_dds_profile.py checks it), loopback-only transports and the
  discovery LOCALHOST means. ros_fdsmc/protocol/dds_profile.py picks this file and sets
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT with it: under LOCALHOST, rmw_fastrtps 8.4
  appends its own UDPv4 transport (sockets on 0.0.0.0 and every interface) to the profile's;
  under SYSTEM_DEFAULT it leaves transports and discovery to the profile. Discovery subnet
  uses fastdds.xml and the built-in transports.

  - udp_loopback: UDPv4 with the interface allow-list 127.0.0.1 (Fast DDS 2.x calls it
    interfaceWhiteList): every UDP socket on 127.0.0.1; maxInitialPeersRange 32 as rmw's
    LOCALHOST (participants 0 .. 31 of a host are found).
  - shm: the shared-memory transport (what makes the graph fast: every sample between two
    processes of this host goes through it).
  - useBuiltinTransports false: only those two.
  - builtin: unicast discovery on 127.0.0.1 (no multicast locator), initial peer 127.0.0.1:
    what rmw's LOCALHOST sets, so processes started with plain LOCALHOST find these and are
    found by them.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="ros_fdsmc_localhost" is_default_profile="true">
    <rtps>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>udp_loopback</transport_id>
        <transport_id>shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>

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
