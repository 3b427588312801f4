# Parameters of controller_node (defaults). Every one is declared with a descriptor:
#   ros2 param describe /auv/controller <name>
/**/controller:
  ros__parameters:
    # control law: paper (Sahu & Subudhi eqs. 9-11, 37), slotine-li (body-frame adaptive, 12 parameters), pd (K_D s only), computed-torque (slotine-li with fixed nominal parameters) [read-only]
    law: 'paper'
    # adaptation gain Gamma: default (paper law: as printed; slotine-li: recommended), paper (printed, only semi-definite), recommended (positive definite) or custom (the gamma parameter)
    gamma_preset: 'default'
    # diagonal of Gamma in force, one per estimated parameter, >= 0, <= 1e+06; given alone it makes gamma_preset custom
    gamma: [200.0, 10.0, 20.0, 10.0, 20.0, 10.0, 10.0, 10.0]
    # diagonal of K_D in force (x, y, z, psi), > 0, <= 100000; given alone it makes gain_preset default
    k_d: [10.0, 20.0, 50.0, 10.0]
    # diagonal of Lambda in force (x, y, z, psi), > 0, <= 1000; given alone it makes gain_preset default
    lambda: [50.0, 10.0, 20.0, 20.0]
    # default: k_d and lambda as given; auto: the gain rule's (docs/sensor-rates.md) from the default gains, for the control rate, expected_odom_rate, or else the odometry rate and delay measured while it arrives (changed only while not commanding); k_d or lambda given win. k_d and lambda show the gains in force
    gain_preset: 'default'
    # odometry rate (Hz) gain_preset auto chooses the gains for; 0: the measured rate
    expected_odom_rate: 0.0
    # odometry delay (s) gain_preset auto chooses the gains for with expected_odom_rate
    expected_odom_delay: 0.0
    # commands per second (Hz, node clock) computed from the newest odometry state, stamped with their own time; 0: each odometry sample is answered when it arrives, stamped with its time. gain_preset auto then chooses the gains for this rate. Must be faster than 1 / output_timeout [read-only]
    control_rate: 0.0
    # with control_rate: predict the newest state from its stamp to the time of each command through the nominal model under the wrench commanded meanwhile (false: use it as it is)
    odom_delay_compensation: true
    # longest prediction (s) of odom_delay_compensation; a state older than this is predicted this far only
    max_prediction: 0.5
    # nominal m11, m22, m33, m44 (kg, kg m^2) that alpha0_fraction scales [read-only]
    nominal_mass: [100.0, 109.0, 125.0, 28.8]
    # nominal linear damping Xu, Yv, Zw, Nr [read-only]
    nominal_damping_linear: [10.0, 0.0, 10.0, 1.8]
    # nominal quadratic damping Xuu, Yvv, Zww, Nrr [read-only]
    nominal_damping_quadratic: [222.15, 400.18, 225.76, 11.78]
    # initial estimate as a fraction of the nominal parameters [read-only]
    alpha0_fraction: 0.5
    # robust modification: projection (default: estimates kept in projection_bounds x nominal, masses > 0, damping >= 0), none (the paper's law as printed, for its reproduction), leakage (sigma-modification towards the initial estimate), deadzone (no adaptation while |s| < deadzone)
    adaptation: 'projection'
    # projection: [low, high] factors of the nominal parameters (a zero nominal is only kept >= 0)
    projection_bounds: [0.25, 2.0]
    # leakage: sigma, 1/s
    leakage_sigma: 0.05
    # deadzone: |s| below which adaptation stops
    deadzone: 0.01
    # wrench limits always applied: vehicle ([250.0, 250.0, 250.0, 50.0]), paper (large enough to reproduce the paper's figures unclipped: [5000.0, 5000.0, 25000.0, 500.0]) or custom (the saturation parameter)
    saturation_preset: 'vehicle'
    # body-frame wrench limits in force |X|, |Y|, |Z| (N), |N| (N m), each > 0 and <= 1e+06; given alone it makes saturation_preset custom. Adaptation stops on a saturated axis. Raising it (or a gain) while the lifecycle is active is refused
    saturation: [250.0, 250.0, 250.0, 50.0]
    # odometry or reference older than this (s, node clock) is not used: no command is published from it
    stale_timeout: 0.5
    # seconds (timeout clock: steady, or sim time in simulation) without accepted odometry or reference after which the state is STALE: adaptation frozen, the safe output published
    watchdog_timeout: 0.5
    # safe output while STALE: zero (a zero wrench) or hold (the last command again, with its own stamp, for hold_timeout, then zero); every other state that is not ACTIVE, ESTOP included, publishes zero
    watchdog_action: 'zero'
    # watchdog_action hold: how long (s, timeout clock) after the last command it is repeated
    hold_timeout: 0.5
    # an activation while odometry flows holds the pose of the first sample after it, at rest, until a reference window is accepted, for this long at most (s, node clock); then, with no reference, nothing is commanded (STALE). 0: no command before a reference
    activation_hold: 5.0
    # odometry or reference faster than this (m/s, |linear velocity|) is rejected
    max_speed: 10.0
    # odometry or reference turning faster than this (rad/s, |angular velocity|) is rejected
    max_yaw_rate: 5.0
    # reference acceleration, or odometry velocity change between samples / dt, beyond this (m/s^2) is rejected
    max_acceleration: 100.0
    # odometry whose position is further than this (m) from where its own velocity puts it is a jump: not followed (zero wrench, NAVIGATION) until it agrees again or ~/accept_navigation
    max_position_jump: 1.0
    # odometry or reference position farther than this (m) from the origin is rejected
    max_distance: 10000.0
    # odometry or a reference window stamped further ahead of the node clock than this (s) is rejected (clock skew); must cover a lockstep plant's clock lag of clock_every x dt
    max_future: 0.5
    # odometry stamps going back by more than this (s) while the source is live mean a second source: CONFLICT; less is dropped as out of order
    max_stamp_regression: 0.1
    # while active, no command out for this long (s, timeout clock) makes the state STALE with the reason, and the safe output starts
    output_timeout: 0.3
    # configure and activate the lifecycle node at start (simulation); on a vehicle leave false and activate with ros2 lifecycle [read-only]
    autostart: false
    # no law command during this long (s, steady clock) after the node starts, then not before the e-stop subscription has matched every latched publisher listed and heard it, so that an e-stop latched before it started (transient local) wins over the first command; -1: the DDS participants' announcement period plus a margin (1 s with the project's Fast DDS profile, 3.5 s without) [read-only]
    estop_listen: -1.0
    # no law command before a recorder (a node named recorder or rosbag2_recorder) has matched cmd_wrench: set when recording, so the bag holds every command (commands are volatile)
    require_recorder: false
    # accepted world frame ids of odometry; *_ned is NED, any other ENU (REP-103), converted on input; the child frame *_frd is FRD, any other FLU, and the wrench is published in the child frame's convention
    odom_frame_ids: ['odom_ned', 'odom']
    # accepted frame ids of the reference window (the world frame it is expressed in): *_ned is NED, any other ENU (REP-103), converted on input
    reference_frame_ids: ['odom_ned', 'odom']
    # rotate a world-frame law's force (paper, pd) into the body frame before publishing (false: publish it as if it were body-frame, the paper taken literally)
    inertial_to_body: true
    # odometry (and a reference) with roll or pitch beyond this (rad) is not followed: the 4-DOF laws take the vehicle as level; zero wrench (NAVIGATION) until it is within it again
    max_roll_pitch: 0.5
    # odometry whose heading is further than this (rad) from where its own yaw rates put it is a jump, and so is a reference heading that far from its rate or from the window before: not followed
    max_heading_jump: 0.3
    # odometry position drifting from its own velocity faster than this (m/s) reaches max_position_jump from its track and is a jump (the track follows the odometry with time constant max_position_jump / this)
    max_velocity_mismatch: 1.0
    # odometry that moved further than this (m) from the sample before, beyond what their velocities say, is a jump (each step of a solution that chatters or creeps): not followed
    max_position_step: 0.25
    # as max_position_step, for the heading (rad, beyond what the yaw rates say)
    max_heading_step: 0.1
    # a reference yaw acceleration beyond this (rad/s^2) is rejected
    max_yaw_acceleration: 10.0
    # a reference window whose points move further than their velocities say by more than this (m), or that is further than this from the window in use at the same time, is rejected
    max_reference_step: 0.25
