<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of everything the bicopter project starts (bicopter_common.env): shared
  memory, and UDPv4 on 127.0.0.1 only, for discovery and data. Discovery is unicast to the
  initial peer 127.0.0.1 (participants 0…31 of the domain on this host); nothing listens on,
  or sends to, another interface, and there is no multicast.

  It is the default participant profile, loaded through FASTRTPS_DEFAULT_PROFILES_FILE with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT: under LOCALHOST, rmw_fastrtps 8.4 adds a UDPv4
  transport of its own that binds every interface, whatever the profile says.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>bicopter_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>bicopter_udp_loopback</transport_id>
        <type>UDPv4</type>
        <!-- how many participants of the domain discovery reaches on this host (rmw's
             LOCALHOST uses 32 too); each is one ROS process -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="bicopter_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <!-- a unicast locator of its own also keeps Fast DDS from adding its multicast one -->
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>bicopter_shm</transport_id>
          <transport_id>bicopter_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
