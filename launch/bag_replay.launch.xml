<?xml version="1.0"?>
<!--
  Bag replay: the player publishes the recorded /tf, /tf_static (sensor mount and hand
  attachments) and /clock; finger_synth_node, robot_state_publisher and RViz run on that clock.
    ros2 launch finger_synth bag_replay.launch.xml bag:=/path/bag model:=/path/model.npz
  player:=ros2 (default) runs ros2 bag play (with clock); player:=replay runs finger_synth's own
  replay node (no rosbag2 needed). Bags from finger_synth bag (or recorded from kinect_bridge)
  hold everything needed. A bag that also holds the synthesis node's recorded output (the
  demo's) plays it on /finger_joint_states_recorded, so that it does not mix with the live
  node's /finger_joint_states.
-->
<launch>
  <arg name="bag" description="rosbag2 directory with /tf and /tf_static"/>
  <arg name="model" description="finger model file (.npz) from finger_synth train"/>
  <arg name="player" default="ros2" description="ros2 (ros2 bag play) or replay (finger_synth)"/>
  <arg name="rate" default="1.0" description="playback rate factor"/>
  <arg name="use_sim_time" default="true" description="every node on the bag's /clock"/>
  <arg name="body_id" default="1" description="body whose hands RViz shows"/>
  <arg name="rviz" default="true" description="start RViz"/>

  <executable cmd="ros2 bag play $(var bag) --clock --rate $(var rate)
                   --remap=/finger_joint_states:=/finger_joint_states_recorded" output="screen"
              if="$(eval '&quot;$(var player)&quot; == &quot;ros2&quot;')"/>
  <node pkg="finger_synth" exec="replay" name="replay" output="screen"
        if="$(eval '&quot;$(var player)&quot; == &quot;replay&quot;')">
    <param name="bag" value="$(var bag)"/>
    <param name="rate" value="$(var rate)"/>
    <remap from="/finger_joint_states" to="/finger_joint_states_recorded"/>
  </node>

  <node pkg="finger_synth" exec="finger_synth_node" name="finger_synth_node" output="screen">
    <param from="$(find-pkg-share finger_synth)/config/finger_synth.yaml"/>
    <param name="model_path" value="$(var model)"/>
    <param name="per_body_topics" value="true"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
  </node>

  <include file="$(find-pkg-share finger_synth)/launch/hands_display.launch.xml">
    <arg name="body_id" value="$(var body_id)"/>
    <arg name="use_sim_time" value="$(var use_sim_time)"/>
    <arg name="rviz" value="$(var rviz)"/>
  </include>
</launch>
