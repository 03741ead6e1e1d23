<?xml version="1.0" encoding="UTF-8" ?>
<!-- Transport between onboard computers: UDPv4 only, with 4 MB socket buffers (the default ~212 KB
     loses most ground tiles at 55 Hz), datagrams for jumbo frames (MTU 9000) and reliable realtime
     tiles. Raise the kernel limits too:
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
        <!-- Each datagram fits one jumbo Ethernet frame (MTU 9000, headers included): a lost frame
             loses one fragment, which the reliable writer sends again, not a whole 64 KB datagram
             (44 frames at MTU 1500). The network needs jumbo frames (deploy/README.md) -->
        <maxMessageSize>8900</maxMessageSize>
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
    <!-- camera_node -> fusion_node in realtime, 55 Hz per camera, ~0.3-1 MB each. Reliable, as a
         tile spans about 130 datagrams and a network that loses 1 % of its frames would lose most
         tiles. The writer heartbeats every 3 ms and answers a NACK at once; the reader answers a
         heartbeat after 4 ms, once the fragments still in flight are in (answering at once, it
         asked for them: each tile went 2.7 times, tile_loss_test), so a repair takes ~10 ms, within
         fusion's wait. The writer keeps only the
         last 2 tiles: an older one is given up, never waited for. The reader's history is shared
         by every camera's writer (unkeyed topic): 2 for each of up to 8 -->
    <data_writer profile_name="ground_tiles">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>2</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>3000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="ground_tiles">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>4000000</nanosec></heartbeatResponseDelay>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
