<?xml version="1.0" encoding="UTF-8"?>
<!--
  dock_sim's Fast DDS profile (Fast DDS 2.14, rmw_fastrtps of ROS 2 Jazzy). Every process of a
  graph dock_sim starts reads it through FASTRTPS_DEFAULT_PROFILES_FILE, and so does a dock_sim
  node started by hand when that variable is unset (dock_sim.fastdds). rmw_fastrtps starts each
  participant and writer from these defaults and then sets the ROS QoS (reliability, history,
  durability, ...), discovery range and transports itself; the two settings below are left alone.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="dock_sim_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <!-- A participant repeats its announcement this often (Fast DDS: 3 s). One that
                 another process missed was found only at the next one: a new participant
                 took up to 2.4-2.9 s to see a running node's topics; 0.12-0.75 s with this. -->
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="dock_sim_writer" is_default_profile="true">
      <times>
        <!-- A reliable writer with unacknowledged samples sends a heartbeat this often
             (Fast DDS: 3 s). A reader asks for a lost sample only after one, so a writer that
             has gone quiet had its last samples resent seconds late: 1.5-5.5 s; 0.07-0.24 s
             with this. dock_sim.fastdds.HEARTBEAT_PERIOD_S is this value. -->
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
