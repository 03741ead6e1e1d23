<?xml version="1.0" encoding="UTF-8" ?>
<!-- For networks without multicast: every participant is a client of a Fast DDS discovery server,
     started on the central computer with
       fast-discovery-server -i 0 -l 192.168.10.1 -p 11811
     Edit the server address below to the central computer's. UDPv4 with 4 MB socket buffers, as in
     multi_host_udp.xml. Load with qos.xml. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="asparagus_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator>
                    <udpv4>
                      <address>192.168.10.1</address>
                      <port>11811</port>
                    </udpv4>
                  </locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
        <!-- A remote participant's addresses kept (the library keeps 4): a computer with more
             interfaces (the camera server of an 8-camera run_multihost.sh has 9) was reached on
             the wrong ones, or not at all -->
        <allocation><remote_locators><max_unicast_locators>16</max_unicast_locators></remote_locators></allocation>
      </rtps>
    </participant>
  </profiles>
</dds>
