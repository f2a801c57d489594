<!-- The handover node beside the PR2's controllers: `roslaunch handover_clients handover_robot.launch connect:=tcp/PLANNER:7447` -->
<launch>
  <arg name="connect" default="tcp/127.0.0.1:7447" doc="zenoh endpoint of the planner (or of a router, with mode:=client)"/>
  <arg name="mode" default="peer" doc="zenoh session mode: peer, or client of a router"/>
  <arg name="velocity_scale" default="0.5" doc="fraction of the arm's velocity limits"/>
  <arg name="approach" default="0.1" doc="pre-handover back-off of the tool, metres"/>
  <arg name="pull_effort" default="5.0" doc="newtons of change in the gripper's effort that count as the person's pull"/>
  <arg name="pull_timeout" default="30.0" doc="seconds to wait for the pull before keeping the object"/>
  <node name="handover_robot" pkg="handover_clients" type="handover_robot" output="screen" required="true"
        args="--connect $(arg connect) --mode $(arg mode) --velocity-scale $(arg velocity_scale) --approach $(arg approach) --pull-effort $(arg pull_effort) --pull-timeout $(arg pull_timeout)"/>
</launch>
