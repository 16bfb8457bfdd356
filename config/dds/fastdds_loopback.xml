<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the twin: every socket on 127.0.0.1, nothing on the LAN.

  Used by default (make targets, tests, bringup) through FASTRTPS_DEFAULT_PROFILES_FILE,
  which Fast DDS 2.14 (rmw_fastrtps_cpp 8.4) reads when a participant is created, with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT so that rmw applies this profile as it is
  (its LOCALHOST range adds a UDPv4 transport on every interface and a 0.0.0.0 locator).
  One UDPv4 transport restricted to the loopback interface replaces the built-in
  transports (UDPv4 on every interface plus shared memory); discovery and user data are
  unicast to 127.0.0.1 (no multicast: a multicast receiver would bind 0.0.0.0). Discovery
  reaches the first 32 participants (processes) of a domain on this host.

  To run against a rig on another host, see README.md "Network: loopback by default".
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>amb_udp_loopback</transport_id>
        <type>UDPv4</type>
        <!-- participants (processes) per host and domain that discovery reaches -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="amb_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>amb_udp_loopback</transport_id>
        </userTransports>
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
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
