<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile for the cellworld node, applied through FASTRTPS_DEFAULT_PROFILES_FILE
     together with RMW_FASTRTPS_USE_QOS_FROM_XML=1 (the node sets both unless the environment
     names a profile file of its own). With that variable rmw_fastrtps takes each writer's
     publication mode and history memory policy from here instead of its own defaults; every
     other QoS still comes from the node's QoS profiles.

     - Transports: clouds and images are far above the default shared-memory segment (512 KB),
       where they are lost or slow. A 100 MB segment carries them; UDPv4 stays for other hosts.
       With discovery kept to this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, no
       ROS_STATIC_PEERS) the node uses a copy without cellworld_udp in userTransports
       (cellworld_ros/ros/middleware.py): UDP on this host then comes from what rmw_fastrtps sets
       up for it, and with this transport beside that, a subscriber that was up before the node
       often found it only at its next periodic announcement, seconds later.
     - Writers publish synchronously with a history that grows as needed (what rmw_fastrtps
       does by default), except the large ones (the cloud, the markers, the default camera's
       images): they publish asynchronously. publish() returns once the sample is in the
       writer's history and Fast DDS's own thread sends its fragments, so the node's thread
       does not wait for a 20 MB cloud to reach each subscriber. Profiles are matched by topic
       name: a camera of another name, or a remapped node, publishes synchronously. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>cellworld_shm</transport_id>
      <type>SHM</type>
      <segment_size>104857600</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>cellworld_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="cellworld_large_messages" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>cellworld_shm</transport_id>
        <transport_id>cellworld_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <!-- as rmw_fastrtps sets them: discovery data larger than the preallocated 5000 bytes -->
        <readerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</readerHistoryMemoryPolicy>
        <writerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</writerHistoryMemoryPolicy>
        <discovery_config>
          <!-- announce often at start: a subscriber that missed the first few announcements
               would otherwise wait for the next periodic one (seconds) -->
          <initialAnnouncements>
            <count>20</count>
            <period><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <!-- Reliable writers repair a lost sample at the next heartbeat: Fast DDS's default is every
       3 s, which a late joiner of a latched topic would sometimes wait for. -->
  <data_writer profile_name="cellworld_writer" is_default_profile="true">
    <qos><publishMode><kind>SYNCHRONOUS</kind></publishMode></qos>
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_reader profile_name="cellworld_reader" is_default_profile="true">
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
  </data_reader>
  <data_writer profile_name="/cellworld/points">
    <qos><publishMode><kind>ASYNCHRONOUS</kind></publishMode></qos>
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="/cellworld/markers">
    <qos><publishMode><kind>ASYNCHRONOUS</kind></publishMode></qos>
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="/cellworld/camera/main/image_raw">
    <qos><publishMode><kind>ASYNCHRONOUS</kind></publishMode></qos>
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="/cellworld/camera/main/depth/image_raw">
    <qos><publishMode><kind>ASYNCHRONOUS</kind></publishMode></qos>
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="/cellworld/camera/main/labels/image_raw">
    <qos><publishMode><kind>ASYNCHRONOUS</kind></publishMode></qos>
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
