<?xml version="1.0"?>
<!--
  Bag replay: ros2 bag play publishes the recorded /tf, /tf_static (sensor mount and hand
  attachments) and /clock; finger_synth_node, robot_state_publisher and RViz run on that clock.
    ros2 launch finger_synth bag_replay.launch.xml bag:=/path/bag model:=/path/model.npz
  Bags from finger_synth bag (or recorded from kinect_bridge) hold everything needed.
-->
<launch>
  <arg name="bag" description="rosbag2 directory with /tf and /tf_static"/>
  <arg name="model" description="finger model file (.npz) from finger_synth train"/>
  <arg name="rate" default="1.0" description="playback rate factor"/>
  <arg name="body_id" default="1" description="body whose hands RViz shows"/>
  <arg name="rviz" default="true" description="start RViz"/>

  <executable cmd="ros2 bag play $(var bag) --clock --rate $(var rate)" output="screen"/>

  <node pkg="finger_synth" exec="finger_synth_node" name="finger_synth_node" output="screen">
    <param from="$(find-pkg-share finger_synth)/config/finger_synth.yaml"/>
    <param name="model_path" value="$(var model)"/>
    <param name="per_body_topics" value="true"/>
    <param name="use_sim_time" value="true"/>
  </node>

  <include file="$(find-pkg-share finger_synth)/launch/hands_display.launch.xml">
    <arg name="body_id" value="$(var body_id)"/>
    <arg name="use_sim_time" value="true"/>
    <arg name="rviz" value="$(var rviz)"/>
  </include>
</launch>
