# Parameters of plant_node (defaults). Every one is declared with a descriptor:
#   ros2 param describe /auv/plant <name>
/**/plant:
  ros__parameters:
    # paper: decoupled world-frame model of the paper; body: J(psi), Coriolis, damping on the current-relative velocity of the 4-DOF model; body6: the 6-DOF vehicle `vehicle` (Fossen, restoring forces; roll and pitch left to its own stability; mass and damping are then its x, y, z, yaw view) [read-only]
    model: 'paper'
    # the 6-DOF vehicle of model body6 [read-only]
    vehicle: 'paper'
    # odometry rate, Hz; 0: with every integration step. 1/odom_rate must be a whole number of steps dt [read-only]
    odom_rate: 0.0
    # odometry delay, s: a sample is published this long after the state it measures (stamped with that state's time); a whole number of steps dt [read-only]
    odom_delay: 0.0
    # poses of the vehicle's trail on odom/trail (nav_msgs/Path, one pose per odometry sample, oldest dropped); 0: no trail [read-only]
    trail_length: 0
    # thruster layout (a preset: bluerov2-heavy, vectored4, or a layout YAML file): the wrench goes through allocation and the thruster model instead of being applied exactly. realtime: the plant takes thrusters/setpoints (allocator_node); lockstep: it allocates each stamped cmd_wrench itself (the allocator's core) and publishes what allocator_node would; empty: the wrench is applied exactly [read-only]
    thrusters: ''
    # first-order lag of each thruster's thrust, s; 0: none [read-only]
    thruster_time_constant: 0.0
    # names (comma-separated, as in the layout) of thrusters that give no thrust whatever they are told: a failure as a disturbance; empty: none [read-only]
    failed_thrusters: ''
    # m11, m22, m33 (kg), m44 (kg m^2), added mass included
    mass: [100.0, 109.0, 125.0, 28.8]
    # linear damping Xu, Yv, Zw, Nr
    damping_linear: [10.0, 0.0, 10.0, 1.8]
    # quadratic damping Xuu, Yvv, Zww, Nrr
    damping_quadratic: [222.15, 400.18, 225.76, 11.78]
    # ocean current, world frame (NED), m/s; body model only; the mean of the Gauss-Markov current if that is on
    current: [0.0, 0.0, 0.0]
    # time constant T of the first-order Gauss-Markov current around current, s; 0: constant current [read-only]
    current_gm_time_constant: 0.0
    # stationary standard deviation of the Gauss-Markov current per world axis, m/s (needs T > 0; body model only) [read-only]
    current_gm_sigma: 0.0
    # std of the white noise on the published pose x, y, z (m), psi (rad); 0: none [read-only]
    noise_pose_std: [0.0, 0.0, 0.0, 0.0]
    # std of the white noise on the published body twist u, v, w (m/s), r (rad/s); 0: none [read-only]
    noise_twist_std: [0.0, 0.0, 0.0, 0.0]
    # seed of the current process and the measurement noise (separate streams) [read-only]
    seed: 0
    # scale factors (> 0) of the true plant on mass (4), damping_linear (4), damping_quadratic (4); the controller is told the unscaled (nominal) ones
    mismatch: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    # integration step (fixed-step RK4), s [read-only]
    dt: 0.01
    # lockstep: step when the command for the current step has arrived; realtime: step on the wall clock with the latest command [read-only]
    clock_mode: 'lockstep'
    # start pose [x, y, z, psi], m and rad [read-only]
    initial_pose: [0.0, 0.0, 0.0, 0.0]
    # start body twist [u, v, w, r] [read-only]
    initial_twist: [0.0, 0.0, 0.0, 0.0]
    # simulated seconds after which the node exits; 0: never [read-only]
    duration: 0.0
    # subscribers on odom (controller, recorder) to wait for before the first step, so no sample is lost to discovery [read-only]
    min_odom_subscribers: 1
    # lockstep: odometry samples the recorder may be behind (by its recorder/progress reports) before the plant waits for it, so a run faster than its recording slows down instead of losing samples from the bag; 0: never wait [read-only]
    recorder_lag_limit: 0
    # lockstep, recorder_lag_limit > 0: wall seconds without a progress report while waiting, after which the plant steps on without the recorder (and logs an error once) [read-only]
    recorder_timeout: 5.0
    # wall seconds without the command for the current state (lockstep) or without a first command (realtime, before the clock starts) after which the current clock and odometry are sent again
    resend_period: 0.25
    # realtime: a command older than this (wall s) is replaced by zero wrench
    command_timeout: 0.5
    # a command with a force (N) or moment (N m) component beyond this in magnitude is refused as absurd: zero wrench is applied instead and it is counted
    max_wrench: 100000.0
    # odometry frames: ned (odom_ned / base_link_frd, marine) or enu (odom / base_link, REP-103 ENU / FLU, as many vehicle drivers publish); commands are read in the convention of their frame_id [read-only]
    frame_convention: 'ned'
    # /clock goes out with every clock_every-th step (and with every resend); 1: every step. Keep it at most the trajectory node's horizon_steps / 4 [read-only]
    clock_every: 5
    # reliability the cmd_wrench subscription requests: reliable, or best_effort (less CPU at high rates, no retransmission; a lost command in lockstep costs one resend_period) [read-only]
    loop_reliability: 'reliable'
