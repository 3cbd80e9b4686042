<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile for the cellworld node: clouds and images are far above the default
     shared-memory segment (512 KB), where they are lost or slow. A 100 MB segment carries them;
     UDPv4 stays for other hosts. Applied through FASTRTPS_DEFAULT_PROFILES_FILE. -->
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
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
