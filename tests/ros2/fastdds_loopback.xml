<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant profile for the interop tests: UDPv4 on 127.0.0.1 only
     (no shared memory, no other interface). Used together with
     ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, which gives localhost initial peers. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback_only</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="smcspo_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>udp_loopback_only</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
