<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS settings for siad-sim (loaded through FASTDDS_DEFAULT_PROFILES_FILE by siad-sim's
  ROS environment; ROS QoS still comes from the nodes).

  Participant: a run's graph lives on this host only. Shared memory carries the data; UDP is
  bound to the loopback interface (no socket on any other interface), with unicast discovery
  to the 127.0.0.1 ports of participants 0-31 (lo has no MULTICAST flag). Discovery is fast:
  20 initial announcements 100 ms apart and a 1 s lease announcement, so that processes
  started in any order find each other within a fraction of a second (measured with the
  defaults: publishers matched about 3 s after the nodes existed, waiting for the 3 s lease
  announcement). The orchestrator sets ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT for its
  own processes so that these settings are authoritative; a team's node started with
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST discovers them through the same loopback ports.

  Writers: lockstep waits for every sample, so a sample lost on the shared-memory transport
  under CPU load must be repaired quickly: the default writer heartbeat period is 3 s, longer
  than the 2 s acknowledgement timeout that declares a node hung. 100 ms heartbeats repair a
  loss within ~0.2 s for ~10 % of the graph's CPU (measured with 50 ms heartbeats). Measured: a
  reliable sample between two processes is acknowledged in 50-80 ms instead of 2.6-3.0 s.
  (Setting the readers' heartbeat_response_delay as well stopped acknowledgements here.)
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>siad_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>siad_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="lo" netmask_filter="OFF"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="siad_sim_participant" is_default_profile="true">
      <rtps>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <userTransports>
          <transport_id>siad_shm</transport_id>
          <transport_id>siad_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="siad_sim_writer" is_default_profile="true">
      <times>
        <heartbeat_period><sec>0</sec><nanosec>100000000</nanosec></heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>
