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
    </rtps>
  </participant>
</profiles>
