<?xml version="1.0"?>
<!--
  finger_synth hands - both hands of the performer, 20 one-axis revolute joints each
  (lh_/rh_ + FINGER_JOINTS of finger_synth.motion.finger_angles), human joint limits in
  radians, primitive geometry. Generated once and kept by hand; tests check names, limits
  and forward kinematics (test/test_urdf_hands.py). No colon-space or space-hash anywhere in
  this file, so that a launch file can pass it through its YAML-parsed param value.

  Limits. They hold what real captures reach, since the synthesis node clips its output to
  them - MCP flexion -0.8 to 2.3 (ZEGGS take 067 closes to 127 degrees, hyperextends to -39),
  MCP abduction -0.8 to 0.5 (little finger -0.85 to 0.65; BEAT2 reaches -45 degrees), thumb
  CMC flexion down to -0.9 (ZEGGS -45 degrees); each a little past the 0.5 to 99.5 percent
  range of those takes' extracted angles.

  Attachment. robot_state_publisher publishes the finger joints and the fixed joints below
  lh_mount / rh_mount. The floating joints hands_root -> lh_mount / rh_mount are never
  published by robot_state_publisher (it skips floating joints); instead the kinect_bridge
  publishes, for each body id k in its hand_body_ids parameter, static identity transforms
  kinect_sensor -> body_k/hands_root, wrist_left_k -> body_k/lh_mount and
  wrist_right_k -> body_k/rh_mount. Run one robot_state_publisher per body with
  frame_prefix body_k/ and joint_states remapped to /finger_joint_states/body_k.

  Hand frame (lh_palm, rh_palm) - origin at the wrist, y toward the fingers (distal),
  z out of the palm (palmar), x = y cross z (radial for the right hand, ulnar for the left).
  Flexion is positive when a finger curls toward the palm; abduction positive away from the
  middle finger (the middle finger radially); thumb CMC abduction positive toward the palm.
  The two-axis joints (finger MCP, thumb CMC) chain flexion first, then abduction about the
  flexed bone, the order in which finger_synth.motion.finger_angles decomposes a rotation (so
  abduction keeps its meaning at any flexion, a closed fist included).
-->
<robot name="finger_synth_hands">
  <material name="skin"><color rgba="0.87 0.72 0.62 1.0"/></material>
  <link name="hands_root"/>
  <!-- left hand. lh_mount is the Kinect wrist frame (y toward the hand, z the
       bone normal); lh_palm has y distal, z palmar, x ulnar. -->
  <joint name="lh_mount_float" type="floating">
    <parent link="hands_root"/>
    <child link="lh_mount"/>
  </joint>
  <link name="lh_mount"/>
  <joint name="lh_palm_mount" type="fixed">
    <parent link="lh_mount"/>
    <child link="lh_palm"/>
    <origin xyz="0 0 0" rpy="0 1.5708 0"/>
  </joint>
  <link name="lh_palm">
    <visual>
      <origin xyz="0 0.045 0" rpy="0 0 0"/>
      <geometry><box size="0.080 0.090 0.025"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_thumb_cmc_flex" type="revolute">
    <parent link="lh_palm"/>
    <child link="lh_thumb_cmc"/>
    <origin xyz="-0.028 0.022 0.012" rpy="0 0 0.785398"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.9000" upper="1.1000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_thumb_cmc"/>
  <joint name="lh_thumb_cmc_abd" type="revolute">
    <parent link="lh_thumb_cmc"/>
    <child link="lh_thumb_metacarpal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3500" upper="1.2000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_thumb_metacarpal">
    <visual>
      <origin xyz="0 0.0225 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.045" radius="0.011"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_thumb_mcp" type="revolute">
    <parent link="lh_thumb_metacarpal"/>
    <child link="lh_thumb_proximal"/>
    <origin xyz="0 0.045 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.3500" upper="1.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_thumb_proximal">
    <visual>
      <origin xyz="0 0.0165 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.033" radius="0.0095"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_thumb_ip" type="revolute">
    <parent link="lh_thumb_proximal"/>
    <child link="lh_thumb_distal"/>
    <origin xyz="0 0.033 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.4000" upper="1.4500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_thumb_distal">
    <visual>
      <origin xyz="0 0.0135 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.027" radius="0.009"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_thumb_tip_joint" type="fixed">
    <parent link="lh_thumb_distal"/>
    <child link="lh_thumb_tip"/>
    <origin xyz="0 0.027 0" rpy="0 0 0"/>
  </joint>
  <link name="lh_thumb_tip"/>
  <joint name="lh_index_mcp_flex" type="revolute">
    <parent link="lh_palm"/>
    <child link="lh_index_knuckle"/>
    <origin xyz="-0.03 0.09 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8000" upper="2.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_index_knuckle"/>
  <joint name="lh_index_mcp_abd" type="revolute">
    <parent link="lh_index_knuckle"/>
    <child link="lh_index_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8000" upper="0.5000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_index_proximal">
    <visual>
      <origin xyz="0 0.0225 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.045" radius="0.0085"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_index_pip" type="revolute">
    <parent link="lh_index_proximal"/>
    <child link="lh_index_middle"/>
    <origin xyz="0 0.045 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2000" upper="1.9500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_index_middle">
    <visual>
      <origin xyz="0 0.0125 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.025" radius="0.008"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_index_dip" type="revolute">
    <parent link="lh_index_middle"/>
    <child link="lh_index_distal"/>
    <origin xyz="0 0.025 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3000" upper="1.6000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_index_distal">
    <visual>
      <origin xyz="0 0.01 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.02" radius="0.0075"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_index_tip_joint" type="fixed">
    <parent link="lh_index_distal"/>
    <child link="lh_index_tip"/>
    <origin xyz="0 0.02 0" rpy="0 0 0"/>
  </joint>
  <link name="lh_index_tip"/>
  <joint name="lh_middle_mcp_flex" type="revolute">
    <parent link="lh_palm"/>
    <child link="lh_middle_knuckle"/>
    <origin xyz="-0.01 0.093 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8000" upper="2.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_middle_knuckle"/>
  <joint name="lh_middle_mcp_abd" type="revolute">
    <parent link="lh_middle_knuckle"/>
    <child link="lh_middle_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8000" upper="0.5000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_middle_proximal">
    <visual>
      <origin xyz="0 0.025 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.05" radius="0.009"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_middle_pip" type="revolute">
    <parent link="lh_middle_proximal"/>
    <child link="lh_middle_middle"/>
    <origin xyz="0 0.05 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2000" upper="1.9500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_middle_middle">
    <visual>
      <origin xyz="0 0.015 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.03" radius="0.0085"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_middle_dip" type="revolute">
    <parent link="lh_middle_middle"/>
    <child link="lh_middle_distal"/>
    <origin xyz="0 0.03 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3000" upper="1.6000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_middle_distal">
    <visual>
      <origin xyz="0 0.011 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.022" radius="0.008"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_middle_tip_joint" type="fixed">
    <parent link="lh_middle_distal"/>
    <child link="lh_middle_tip"/>
    <origin xyz="0 0.022 0" rpy="0 0 0"/>
  </joint>
  <link name="lh_middle_tip"/>
  <joint name="lh_ring_mcp_flex" type="revolute">
    <parent link="lh_palm"/>
    <child link="lh_ring_knuckle"/>
    <origin xyz="0.011 0.088 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8000" upper="2.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_ring_knuckle"/>
  <joint name="lh_ring_mcp_abd" type="revolute">
    <parent link="lh_ring_knuckle"/>
    <child link="lh_ring_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.8000" upper="0.5000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_ring_proximal">
    <visual>
      <origin xyz="0 0.0235 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.047" radius="0.0085"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_ring_pip" type="revolute">
    <parent link="lh_ring_proximal"/>
    <child link="lh_ring_middle"/>
    <origin xyz="0 0.047 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2000" upper="1.9500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_ring_middle">
    <visual>
      <origin xyz="0 0.014 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.028" radius="0.008"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_ring_dip" type="revolute">
    <parent link="lh_ring_middle"/>
    <child link="lh_ring_distal"/>
    <origin xyz="0 0.028 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3000" upper="1.6000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_ring_distal">
    <visual>
      <origin xyz="0 0.0105 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.021" radius="0.0075"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_ring_tip_joint" type="fixed">
    <parent link="lh_ring_distal"/>
    <child link="lh_ring_tip"/>
    <origin xyz="0 0.021 0" rpy="0 0 0"/>
  </joint>
  <link name="lh_ring_tip"/>
  <joint name="lh_little_mcp_flex" type="revolute">
    <parent link="lh_palm"/>
    <child link="lh_little_knuckle"/>
    <origin xyz="0.031 0.08 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8000" upper="2.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_little_knuckle"/>
  <joint name="lh_little_mcp_abd" type="revolute">
    <parent link="lh_little_knuckle"/>
    <child link="lh_little_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.8500" upper="0.6500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_little_proximal">
    <visual>
      <origin xyz="0 0.0185 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.037" radius="0.0075"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_little_pip" type="revolute">
    <parent link="lh_little_proximal"/>
    <child link="lh_little_middle"/>
    <origin xyz="0 0.037 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2000" upper="1.9500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_little_middle">
    <visual>
      <origin xyz="0 0.0105 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.021" radius="0.007"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_little_dip" type="revolute">
    <parent link="lh_little_middle"/>
    <child link="lh_little_distal"/>
    <origin xyz="0 0.021 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3000" upper="1.6000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="lh_little_distal">
    <visual>
      <origin xyz="0 0.009 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.018" radius="0.0065"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="lh_little_tip_joint" type="fixed">
    <parent link="lh_little_distal"/>
    <child link="lh_little_tip"/>
    <origin xyz="0 0.018 0" rpy="0 0 0"/>
  </joint>
  <link name="lh_little_tip"/>
  <!-- right hand. rh_mount is the Kinect wrist frame (y toward the hand, z the
       bone normal); rh_palm has y distal, z palmar, x radial. -->
  <joint name="rh_mount_float" type="floating">
    <parent link="hands_root"/>
    <child link="rh_mount"/>
  </joint>
  <link name="rh_mount"/>
  <joint name="rh_palm_mount" type="fixed">
    <parent link="rh_mount"/>
    <child link="rh_palm"/>
    <origin xyz="0 0 0" rpy="0 -1.5708 0"/>
  </joint>
  <link name="rh_palm">
    <visual>
      <origin xyz="0 0.045 0" rpy="0 0 0"/>
      <geometry><box size="0.080 0.090 0.025"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_thumb_cmc_flex" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_thumb_cmc"/>
    <origin xyz="0.028 0.022 0.012" rpy="0 0 -0.785398"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9000" upper="1.1000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_thumb_cmc"/>
  <joint name="rh_thumb_cmc_abd" type="revolute">
    <parent link="rh_thumb_cmc"/>
    <child link="rh_thumb_metacarpal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3500" upper="1.2000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_thumb_metacarpal">
    <visual>
      <origin xyz="0 0.0225 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.045" radius="0.011"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_thumb_mcp" type="revolute">
    <parent link="rh_thumb_metacarpal"/>
    <child link="rh_thumb_proximal"/>
    <origin xyz="0 0.045 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3500" upper="1.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_thumb_proximal">
    <visual>
      <origin xyz="0 0.0165 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.033" radius="0.0095"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_thumb_ip" type="revolute">
    <parent link="rh_thumb_proximal"/>
    <child link="rh_thumb_distal"/>
    <origin xyz="0 0.033 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.4000" upper="1.4500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_thumb_distal">
    <visual>
      <origin xyz="0 0.0135 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.027" radius="0.009"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_thumb_tip_joint" type="fixed">
    <parent link="rh_thumb_distal"/>
    <child link="rh_thumb_tip"/>
    <origin xyz="0 0.027 0" rpy="0 0 0"/>
  </joint>
  <link name="rh_thumb_tip"/>
  <joint name="rh_index_mcp_flex" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_index_knuckle"/>
    <origin xyz="0.03 0.09 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8000" upper="2.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_index_knuckle"/>
  <joint name="rh_index_mcp_abd" type="revolute">
    <parent link="rh_index_knuckle"/>
    <child link="rh_index_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.8000" upper="0.5000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_index_proximal">
    <visual>
      <origin xyz="0 0.0225 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.045" radius="0.0085"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_index_pip" type="revolute">
    <parent link="rh_index_proximal"/>
    <child link="rh_index_middle"/>
    <origin xyz="0 0.045 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2000" upper="1.9500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_index_middle">
    <visual>
      <origin xyz="0 0.0125 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.025" radius="0.008"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_index_dip" type="revolute">
    <parent link="rh_index_middle"/>
    <child link="rh_index_distal"/>
    <origin xyz="0 0.025 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3000" upper="1.6000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_index_distal">
    <visual>
      <origin xyz="0 0.01 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.02" radius="0.0075"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_index_tip_joint" type="fixed">
    <parent link="rh_index_distal"/>
    <child link="rh_index_tip"/>
    <origin xyz="0 0.02 0" rpy="0 0 0"/>
  </joint>
  <link name="rh_index_tip"/>
  <joint name="rh_middle_mcp_flex" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_middle_knuckle"/>
    <origin xyz="0.01 0.093 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8000" upper="2.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_middle_knuckle"/>
  <joint name="rh_middle_mcp_abd" type="revolute">
    <parent link="rh_middle_knuckle"/>
    <child link="rh_middle_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.8000" upper="0.5000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_middle_proximal">
    <visual>
      <origin xyz="0 0.025 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.05" radius="0.009"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_middle_pip" type="revolute">
    <parent link="rh_middle_proximal"/>
    <child link="rh_middle_middle"/>
    <origin xyz="0 0.05 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2000" upper="1.9500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_middle_middle">
    <visual>
      <origin xyz="0 0.015 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.03" radius="0.0085"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_middle_dip" type="revolute">
    <parent link="rh_middle_middle"/>
    <child link="rh_middle_distal"/>
    <origin xyz="0 0.03 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3000" upper="1.6000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_middle_distal">
    <visual>
      <origin xyz="0 0.011 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.022" radius="0.008"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_middle_tip_joint" type="fixed">
    <parent link="rh_middle_distal"/>
    <child link="rh_middle_tip"/>
    <origin xyz="0 0.022 0" rpy="0 0 0"/>
  </joint>
  <link name="rh_middle_tip"/>
  <joint name="rh_ring_mcp_flex" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_ring_knuckle"/>
    <origin xyz="-0.011 0.088 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8000" upper="2.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_ring_knuckle"/>
  <joint name="rh_ring_mcp_abd" type="revolute">
    <parent link="rh_ring_knuckle"/>
    <child link="rh_ring_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8000" upper="0.5000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_ring_proximal">
    <visual>
      <origin xyz="0 0.0235 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.047" radius="0.0085"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_ring_pip" type="revolute">
    <parent link="rh_ring_proximal"/>
    <child link="rh_ring_middle"/>
    <origin xyz="0 0.047 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2000" upper="1.9500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_ring_middle">
    <visual>
      <origin xyz="0 0.014 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.028" radius="0.008"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_ring_dip" type="revolute">
    <parent link="rh_ring_middle"/>
    <child link="rh_ring_distal"/>
    <origin xyz="0 0.028 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3000" upper="1.6000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_ring_distal">
    <visual>
      <origin xyz="0 0.0105 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.021" radius="0.0075"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_ring_tip_joint" type="fixed">
    <parent link="rh_ring_distal"/>
    <child link="rh_ring_tip"/>
    <origin xyz="0 0.021 0" rpy="0 0 0"/>
  </joint>
  <link name="rh_ring_tip"/>
  <joint name="rh_little_mcp_flex" type="revolute">
    <parent link="rh_palm"/>
    <child link="rh_little_knuckle"/>
    <origin xyz="-0.031 0.08 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8000" upper="2.3000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_little_knuckle"/>
  <joint name="rh_little_mcp_abd" type="revolute">
    <parent link="rh_little_knuckle"/>
    <child link="rh_little_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8500" upper="0.6500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_little_proximal">
    <visual>
      <origin xyz="0 0.0185 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.037" radius="0.0075"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_little_pip" type="revolute">
    <parent link="rh_little_proximal"/>
    <child link="rh_little_middle"/>
    <origin xyz="0 0.037 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2000" upper="1.9500" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_little_middle">
    <visual>
      <origin xyz="0 0.0105 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.021" radius="0.007"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_little_dip" type="revolute">
    <parent link="rh_little_middle"/>
    <child link="rh_little_distal"/>
    <origin xyz="0 0.021 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3000" upper="1.6000" effort="2.0" velocity="10.0"/>
  </joint>
  <link name="rh_little_distal">
    <visual>
      <origin xyz="0 0.009 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder length="0.018" radius="0.0065"/></geometry>
      <material name="skin"/>
    </visual>
  </link>
  <joint name="rh_little_tip_joint" type="fixed">
    <parent link="rh_little_distal"/>
    <child link="rh_little_tip"/>
    <origin xyz="0 0.018 0" rpy="0 0 0"/>
  </joint>
  <link name="rh_little_tip"/>
</robot>
