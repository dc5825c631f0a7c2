<?xml version="1.0" encoding="UTF-8" ?>
<!--
  slipctl's Fast DDS profile: this host only, over UDP loopback, no shared memory.
  Why: with its shared-memory transport, Fast DDS 2.14 checks a peer's port the
  first time it sends to it and, if the peer's listener has not woken since the
  last watchdog pass, sleeps a third of healthy_check_timeout_ms (1000 ms default:
  333 ms) in the sending thread, holding the writer; a publish then stalls ~0.33 s
  when a tool joins the graph (docs/safety.md, "DDS stalls"). Without the SHM
  transport the participant never opens a peer's port. Peers on the default
  (LOCALHOST: SHM + UDP) settings still discover it through 127.0.0.1 and talk UDP.
  Used with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (LOCALHOST makes rmw_fastrtps
  add its own SHM transport to any profile); applied by slipctl.ros.dds_profile.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>slipctl_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="slipctl_udp_localhost" is_default_profile="true">
    <rtps>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>slipctl_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
