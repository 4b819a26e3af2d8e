# kinect_bridge parameters with their defaults (finger_synth.nodes.kinect_bridge.PARAMETERS;
# a test keeps the two equal). Override per launch: ros2 launch finger_synth live.launch.xml
# source:=json_stream, or -p name:=value on the command line.
kinect_bridge:
  ros__parameters:
    # skeleton source: simulated, file, osc, json_stream, azure_kinect
    source: 'simulated'
    # TF frame the skeleton is published under (REP 103)
    sensor_frame: 'kinect_sensor'
    # prefix of the joint frames <prefix><snake_joint>_<body_id>
    frame_prefix: ''
    # parent of the sensor mount on /tf_static ('': none)
    mount_parent_frame: 'world'
    # sensor position in mount_parent_frame, m
    mount_xyz: [0.0, 0.0, 1.0]
    # sensor roll, pitch, yaw in mount_parent_frame, rad
    mount_rpy: [0.0, 0.0, 0.0]
    # bodies whose hand URDF attachment (body_<id>/...) is published
    hand_body_ids: [1]
    # stamps: 'sensor' (source clock, anchored) or 'receipt' (now)
    time_mode: 'sensor'
    # re-anchor the sensor clock when it is this far from now, s
    max_clock_offset: 0.5
    # most bodies published per sensor frame
    max_bodies: 6
    # publish the skeleton MarkerArray
    publish_markers: true
    # most MarkerArrays per second (RViz needs no more), Hz
    marker_rate: 10.0
    # visualization_msgs/MarkerArray output
    marker_topic: 'skeleton_markers'
    # diagnostic_msgs/DiagnosticArray joint tracking states
    tracking_topic: 'body_tracking'
    # osc/json_stream bind address ('0.0.0.0' to accept a remote host)
    host: '127.0.0.1'
    # osc/json_stream port (0: osc 12345, json_stream 9003)
    port: 0
    # json_stream transport: 'udp' or 'tcp'
    protocol: 'udp'
    # file source: skeleton stream (.jsonl)
    file_path: ''
    # simulated source: BVH file, or corpus:<take> (made in memory)
    bvh_path: 'corpus:rep01'
    # simulated source: BVH unit scale (0.01 for centimetres)
    bvh_scale: 1.0
    # simulated source: mapping preset, YAML file or 'auto' (detect)
    mapping: 'auto'
    # simulated source: sensor rate, Hz
    sim_rate: 30.0
    # simulated source: Kinect-like noise and dropouts
    sim_noise: true
    # simulated source: noise seed
    sim_seed: 0
    # simulated source: number of performers
    sim_bodies: 1
    # file/simulated sources: start again at the end
    loop: true
    # file/simulated sources: playback speed factor
    speed: 1.0
    # azure_kinect source: the driver MarkerArray
    azure_topic: 'body_tracking_data'
    # azure_kinect source: expected marker frame ('': any)
    azure_frame: 'depth_camera_link'
    # dropped-input warnings are summarised this often, s
    warn_period: 5.0
