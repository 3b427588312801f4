<?xml version="1.0" encoding="UTF-8" ?>
<!-- The project's Fast DDS defaults (dds_profile.py says why). rmw_fastrtps applies the
     ROS QoS of each publisher (reliability, history, depth, durability) on top, so only
     what ROS does not set comes from here. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="auv_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <!-- participant announcements every 0.5 s instead of 3 s: a peer that missed
               the first ones is found within half a second -->
          <!-- a participant that stops announcing (a killed process) leaves the graph
               after 3 s instead of 20 s: the controller treats two publishers of its
               input as two vehicles until one is gone -->
          <leaseDuration>
            <sec>3</sec>
            <nanosec>0</nanosec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="auv_default_writer" is_default_profile="true">
    <times>
      <!-- periodic heartbeat of reliable writers: 100 ms instead of 3 s -->
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
      <!-- a NACK for a sample sent less than 50 ms ago is not answered (it may still be
           on its way; a NACK after the next heartbeat gets it resent). With Fast DDS's 0
           the timer expires at once, so every sample sent to a reliable reader arms it
           anew and wakes the event thread (dds_profile.py) -->
      <nackSupressionDuration>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
