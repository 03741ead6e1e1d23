<?xml version="1.0" encoding="UTF-8" ?>
<!-- Transport between onboard computers: UDPv4 only, with 4 MB socket buffers (the default ~212 KB
     loses most ground tiles at 55 Hz). Raise the kernel limits too:
       sysctl -w net.core.rmem_max=8388608 net.core.wmem_max=8388608
     Load with qos.xml. -->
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
        <!-- A remote participant's addresses kept (the library keeps 4): a computer with more
             interfaces (the camera server of an 8-camera run_multihost.sh has 9) was reached on
             the wrong ones, or not at all -->
        <allocation><remote_locators><max_unicast_locators>16</max_unicast_locators></remote_locators></allocation>
      </rtps>
    </participant>
  </profiles>
</dds>
