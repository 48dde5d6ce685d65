<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>team_fsw</name>
  <version>0.1.0</version>
  <description>An example flight-software team package: its own deploy logic as a plug-in and as a ROS 2 node, put in the loop of siad-sim through its flight-software socket.</description>
  <maintainer email="team-fsw@siad-sim.org">team-fsw</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>siad_msgs</exec_depend>
  <exec_depend>siad_sim_nodes</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
