<?xml version="1.0"?>
<!--
  The hands of one performer in RViz: robot_state_publisher serves urdf/hands.urdf with the
  frame prefix body_<body_id>/ (the kinect_bridge attaches those frames to the wrists, see its
  hand_body_ids parameter) and turns that body's finger JointStates into TF (they must come on
  /finger_joint_states/body_<body_id>: finger_synth_node per_body_topics true, as the other
  launch files set it; RViz has no finger links without them); RViz shows the
  skeleton markers, TF and the hands, with a config written for the body at launch
  (finger_synth_rviz_config: RobotModel TF Prefix body_<body_id>). Included by the others.
-->
<launch>
  <arg name="body_id" default="1" description="body whose hands are shown (bridge body id)"/>
  <arg name="use_sim_time" default="false" description="use /clock (true for bag replay)"/>
  <arg name="rviz" default="true" description="start RViz"/>

  <node pkg="robot_state_publisher" exec="robot_state_publisher"
        name="hands_state_publisher" output="screen">
    <param name="robot_description" type="str"
           value="$(command 'cat $(find-pkg-share finger_synth)/urdf/hands.urdf')"/>
    <param name="frame_prefix" value="body_$(var body_id)/"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
    <remap from="joint_states" to="/finger_joint_states/body_$(var body_id)"/>
    <remap from="robot_description" to="/hands_description"/>
  </node>

  <node pkg="rviz2" exec="rviz2" name="rviz2" output="screen" if="$(var rviz)"
        args="-d $(command '$(find-pkg-prefix finger_synth)/lib/finger_synth/finger_synth_rviz_config --body-id $(var body_id)')">
    <param name="use_sim_time" value="$(var use_sim_time)"/>
  </node>
</launch>
