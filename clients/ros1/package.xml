<?xml version="1.0"?>
<!-- A ROS 1 package around the installed `handover-clients` Python distribution, so that roslaunch finds its node:
     put this folder (`python3 -c "import clients.ros1_node as n; print(n.PACKAGE)"`) on ROS_PACKAGE_PATH. -->
<package format="2">
  <name>handover_clients</name>
  <version>0.1.0</version>
  <description>The robot side of the handover planner as a ROS 1 node: plans over zenoh, drives the PR2's right arm and gripper.</description>
  <maintainer email="robot@example.org">handover planner</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
</package>
