<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the zone_group_ros nodes on a live camera (docs/live.md).

  Why: a camera driver publishes raw images best-effort on the middleware's defaults. Between processes on one
  host Fast DDS then tries shared memory, whose segment (512 kB by default, the sender's) holds no 1.5 MB
  960x540 bgr8 frame, and falls back to UDP, whose fragments (64 kB) overflow the receiving socket's buffer
  (the kernel's default, net.core.rmem_default = 212992 bytes): most frames never arrive whole and are dropped
  in silence (measured: 38 of 300 at 30 fps). We cannot configure the camera's process, so this profile sizes
  the receiving side: our participants use UDPv4 only (the sender then sends to us over UDP) with socket buffers
  of 32 MB (five 1080p bgr8 frames).

  The kernel caps a socket buffer at net.core.rmem_max / wmem_max (212992 on many distributions): raise them
  once, as root, or the buffers stay small:
      sudo sysctl -w net.core.rmem_max=33554432 net.core.wmem_max=33554432
  Use: FASTRTPS_DEFAULT_PROFILES_FILE=<this file> (`zone-group launch` sets it for its nodes; for `ros2 run`,
  export it). Our own topics between our nodes go over UDP too (small messages, and images only from the camera).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>zone_group_udp_large</transport_id>
      <type>UDPv4</type>
      <receiveBufferSize>33554432</receiveBufferSize>
      <sendBufferSize>33554432</sendBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="zone_group_live" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>zone_group_udp_large</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
