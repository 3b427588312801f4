# Parameters of trajectory_node (defaults). Every one is declared with a descriptor:
#   ros2 param describe /auv/trajectory <name>
/**/trajectory:
  ros__parameters:
    # paper-circle (Case 1), paper-spiral (Case 2), helix (the spiral, yaw along the tangent), waypoints, lawnmower or excite (persistent excitation of the 12 body-frame parameters)
    scenario: 'paper-circle'
    # circle, spiral and helix radius R, m
    radius: 10.0
    # angular rate w of the circle, spiral and helix, rad/s
    angular_rate: 0.01
    # depth of the circle (z, NED: down positive), m
    depth: 10.0
    # desired yaw psi_d of the circle and spiral, rad (waypoints, helix: the yaw when there is no horizontal motion at all)
    heading: 1.0471975511965976
    # depth of the spiral and helix at t = 0, m
    spiral_start_depth: 0.0
    # spiral and helix descent rate dz/dt, m/s
    descent_rate: 1.0
    # waypoints: flat [t0, x0, y0, z0, t1, x1, y1, z1, ...] (s, m), t strictly increasing, at least 2 points; rest-to-rest quintic segments, yaw along each segment
    waypoints: [0.0, 0.0, 0.0, 0.0, 40.0, 10.0, 0.0, 2.0, 80.0, 10.0, 10.0, 2.0, 120.0, 0.0, 10.0, 2.0, 160.0, 0.0, 0.0, 0.0]
    # waypoints: the yaw turns to the next segment's heading over +- this fraction of the shorter adjacent segment duration around each waypoint
    waypoint_turn_fraction: 0.25
    # lawnmower: start point [x, y, z] of the first leg (m); z is the survey depth
    lawnmower_start: [0.0, 0.0, 0.0]
    # lawnmower: direction of the first leg, rad
    lawnmower_heading: 0.0
    # lawnmower: length of each straight leg, m (at least lawnmower_speed x ramp_time)
    lawnmower_leg_length: 40.0
    # lawnmower: distance between legs, m; positive: next leg to starboard of the first, negative: to port
    lawnmower_spacing: 10.0
    # lawnmower: number of legs
    lawnmower_legs: 4
    # lawnmower: speed along the legs, m/s
    lawnmower_speed: 0.5
    # lawnmower and excite: quintic ramp from rest (and, lawnmower, back to rest at the end), s
    ramp_time: 20.0
    # excite: pose [x, y, z, psi] (m, rad) the sinusoids move around; the reference starts there at rest
    excite_center: [0.0, 0.0, 0.0, 0.0]
    # excite: scale of the designed sinusoids per axis x, y, z, psi (1: within 70 % of 200 N, 200 N, 300 N, 50 N m for the Table-1 vehicle)
    excite_amplitude: [1.0, 1.0, 1.0, 1.0]
    # excite: base angular frequency w0, rad/s (the components are at w0 x sqrt of primes up to 89)
    excite_frequency: 0.1
    # excite: scale the sinusoids (their shape per axis from excite_amplitude) to the largest that keeps the reference within max_speed and max_acceleration, its yaw within max_yaw_rate and max_yaw_acceleration (a vehicle profile's limits): the identification dive, docs/identification.md
    excite_within_limits: false
    # quintic blend-in from blend_from onto the path over this many seconds; 0 disables it
    blend_time: 0.0
    # start pose [x, y, z, psi] of the blend-in (m, rad), vehicle at rest
    blend_from: [0.0, 0.0, 0.0, 0.0]
    # a trajectory changed at run time (scenario or path parameters) takes over with a quintic blend (1 - b) old + b new over this many seconds, continuous in pose, rate and acceleration; 0: at once
    switch_time: 10.0
    # spacing of the published reference samples, s (use the plant step so lockstep samples fall on odometry stamps) [read-only]
    dt: 0.01
    # samples per published reference window
    horizon_steps: 50
    # world frame of the reference [read-only]
    frame_id: 'odom_ned'
    # the planned path published once (latched) on reference/path (nav_msgs/Path), for 3-D views without TF: this many seconds of the trajectory from its start (again from the switch time after a change); 0: no path
    path_duration: 300.0
    # seconds of trajectory time between the poses of reference/path
    path_spacing: 1.0
    # immediate: the scenario's path as its numbers say, from the node's start (simulation); on_request (a vehicle): hold the vehicle's pose (following it until the controller is active), place the path at the vehicle's pose and heading on ~/start and start it from rest within the max_* limits, ~/hold brings it to rest [read-only]
    start_mode: 'immediate'
    # on_request: the controller node whose lifecycle state (its transition_event topic and get_state service) the hold follows; relative to the namespace or absolute [read-only]
    controller: 'controller'
    # on_request: the vehicle's pose is unknown (start refused) when its last odometry arrived longer ago than this, s
    odom_timeout: 1.0
    # the vehicle's speed limit, m/s: a path started on request faster than this is refused; excite_within_limits scales to it
    max_speed: 0.5
    # the vehicle's acceleration limit, m/s^2: a path started on request starts from rest and comes to rest within it; excite_within_limits scales to it
    max_acceleration: 0.2
    # the vehicle's yaw rate limit, rad/s (as max_speed)
    max_yaw_rate: 0.5
    # the vehicle's yaw acceleration limit, rad/s^2 (as max_acceleration)
    max_yaw_acceleration: 0.5
