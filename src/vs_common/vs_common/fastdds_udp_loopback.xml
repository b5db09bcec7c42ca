<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS 2.14 default participant profile: user data and discovery on UDPv4 127.0.0.1 only,
  no shared-memory locators, so no publish() ever opens or health-checks a shared-memory port
  (the 0.1 to 1 s stalls of Fast DDS issue 6535). Enable it in every process of the graph:

    FASTRTPS_DEFAULT_PROFILES_FILE=<this file>   (Fast DDS 2.x reads this name)
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST      (as always here)

  Do not set RMW_FASTRTPS_USE_QOS_FROM_XML: it is not needed, and with it rmw_fastrtps
  ignores RMW_FASTRTPS_PUBLICATION_MODE.

  Why locators and no transport of its own: with LOCALHOST, rmw_fastrtps (Jazzy 8.4) sets
  useBuiltinTransports false and appends a shared-memory and a UDPv4 transport to whatever this
  profile declares. A second, whitelisted UDPv4 transport here would send every datagram twice
  (measured: 23836 against 11956 UDP datagrams for the same 4 s floor run); the shared-memory
  transport stays registered (one 0.5 MB segment per process, /dev/shm/fastrtps_<id>) but,
  with no shared-memory locator announced, carries nothing and opens no port. The initial peer
  keeps discovery on loopback even if a process runs without LOCALHOST.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="vs_udp_loopback" is_default_profile="true">
    <rtps>
      <!-- a receiving socket that holds a burst (a reader's process held for a moment):
           1500 back-to-back samples overflowed the system default (212992 bytes) -->
      <listenSocketBufferSize>4194304</listenSocketBufferSize>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
