# Parameters of trajectory_node (defaults). Every one is declared with a descriptor:
#   ros2 param describe /auv/trajectory <name>
/**/trajectory:
  ros__parameters:
    # paper-circle (Case 1) or paper-spiral (Case 2)
    scenario: 'paper-circle'
    # circle radius R, m
    radius: 10.0
    # angular rate w of the circle, rad/s
    angular_rate: 0.01
    # depth of the circle (z, NED: down positive), m
    depth: 10.0
    # depth of the spiral at t = 0, m
    spiral_start_depth: 0.0
    # spiral descent rate dz/dt, m/s
    descent_rate: 1.0
    # desired yaw psi_d, rad
    heading: 1.0471975511965976
    # quintic blend-in from blend_from onto the path over this many seconds; 0 disables it
    blend_time: 0.0
    # start pose [x, y, z, psi] of the blend-in (m, rad), vehicle at rest
    blend_from: [0.0, 0.0, 0.0, 0.0]
    # spacing of the published reference samples, s (use the plant step so lockstep samples fall on odometry stamps) [read-only]
    dt: 0.01
    # samples per published reference window
    horizon_steps: 50
    # world frame of the reference [read-only]
    frame_id: 'odom_ned'
