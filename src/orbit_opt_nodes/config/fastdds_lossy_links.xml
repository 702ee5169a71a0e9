<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile for evaluators on lossy links (see docs/multihost.md): reliable writers
     send heartbeats every 100 ms instead of 3 s, so a lost fragment of a request or answer is
     repaired in about 0.1 s instead of 3 s. `orbit-opt up --network multihost` and the launch
     file's network:=multihost load it (installed in the package's share/config/); on an
     evaluator host:
       export FASTRTPS_DEFAULT_PROFILES_FILE=<install>/share/orbit_opt_nodes/config/fastdds_lossy_links.xml -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="orbit_opt_lossy_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      <nackResponseDelay><sec>0</sec><nanosec>5000000</nanosec></nackResponseDelay>
    </times>
  </data_writer>
  <data_reader profile_name="orbit_opt_lossy_reader" is_default_profile="true">
    <times>
      <heartbeatResponseDelay><sec>0</sec><nanosec>5000000</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
