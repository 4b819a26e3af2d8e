# Parameters of finger_synth_node (finger_synth/nodes/finger_synth_node.py, table PARAMETERS).
# Times in seconds, rates in Hz. Used by the launch files and by finger_synth_graph.
finger_synth_node:
  ros__parameters:
    # Model file from `finger_synth train` (required; set it on the command line or here).
    model_path: ''
    # Bodies to follow; [] follows every tracked body (one estimator set each).
    body_ids: []
    max_bodies: 6
    # left, right or both.
    hands: both
    # TF layout of the bridge: <frame_prefix><snake_joint>_<body_id> under sensor_frame.
    sensor_frame: kinect_sensor
    frame_prefix: ''
    # All bodies on output_topic (header.frame_id = <frame_prefix>spine_base_<id>); with
    # per_body_topics also on <output_topic>/body_<id>.
    output_topic: /finger_joint_states
    per_body_topics: false
    status_topic: /finger_synth/status
    # Status per body at most this often, and on every mode change (0: every frame).
    status_rate: 10.0
    # Estimator read-out (likeliest, submodel, mixture), how h_t moves the finger means (none,
    # state, pooled) and the smoothing across sub-model switches in frames: the evaluated
    # defaults (finger_synth.learn.readout_defaults.READOUT).
    estimator_output: mixture
    estimator_regression: none
    switch_smoothing: 0.0
    # Critically damped follower of the estimator's output, frames (0: none), and the share of
    # the target's velocity fed forward into it (1: no lag on a ramp).
    follow_time: 3.0
    follow_feedforward: 1.0
    # Share 0..1 of the output from the model's ridge read-out; -1: the share training learned
    # for each hand (0.4 when it learned none; a model without a ridge read-out: 0).
    readout_blend: -1.0
    # Exponential smoothing of the published output (0: none).
    smoothing_time_constant: 0.0
    # Lost or invalid input: held for hold_time, then the fallback (ease, hold or zero).
    fallback: ease
    fallback_time_constant: 0.3
    hold_time: 0.2
    incomplete_wait: 0.05
    lost_timeout: 0.25
    drop_timeout: 3.0
    # A stamp at least this far behind the last one is a bridge restart (estimators reset);
    # less far behind, the frame is out of order and dropped.
    restart_jump: 1.0
    fallback_rate: 30.0
    # Hand URDF whose joint limits clip the output ('' = no clipping); package:// or a path.
    urdf_path: package://finger_synth/urdf/hands.urdf
    # rosbag2 directory to record the output into ('' = none).
    record_bag: ''
    warn_period: 2.0
