# Parameters of controller_node (defaults). Every one is declared with a descriptor:
#   ros2 param describe /auv/controller <name>
/**/controller:
  ros__parameters:
    # control law: paper (Sahu & Subudhi eqs. 9-11, 37), slotine-li (body-frame adaptive, 12 parameters), pd (K_D s only), computed-torque (slotine-li with fixed nominal parameters) [read-only]
    law: 'paper'
    # adaptation gain Gamma: default (paper law: as printed; slotine-li: recommended), paper (printed, only semi-definite), recommended (positive definite) or custom (the gamma parameter)
    gamma_preset: 'default'
    # diagonal of Gamma for gamma_preset custom, one per estimated parameter
    gamma: [200.0, 10.0, 20.0, 10.0, 20.0, 10.0, 10.0, 10.0]
    # diagonal of K_D (x, y, z, psi), > 0
    k_d: [10.0, 20.0, 50.0, 10.0]
    # diagonal of Lambda (x, y, z, psi), > 0
    lambda: [50.0, 10.0, 20.0, 20.0]
    # nominal m11, m22, m33, m44 (kg, kg m^2) that alpha0_fraction scales [read-only]
    nominal_mass: [100.0, 109.0, 125.0, 28.8]
    # nominal linear damping Xu, Yv, Zw, Nr [read-only]
    nominal_damping_linear: [10.0, 0.0, 10.0, 1.8]
    # nominal quadratic damping Xuu, Yvv, Zww, Nrr [read-only]
    nominal_damping_quadratic: [222.15, 400.18, 225.76, 11.78]
    # initial estimate as a fraction of the nominal parameters [read-only]
    alpha0_fraction: 0.5
    # robust modification: none, projection (estimates kept in projection_bounds x nominal), leakage (sigma-modification towards the initial estimate), deadzone (no adaptation while |s| < deadzone)
    adaptation: 'none'
    # projection: [low, high] factors of the nominal parameters (a zero nominal is only kept >= 0)
    projection_bounds: [0.25, 2.0]
    # leakage: sigma, 1/s
    leakage_sigma: 0.05
    # deadzone: |s| below which adaptation stops
    deadzone: 0.01
    # body-frame wrench limits |X|, |Y|, |Z| (N), |N| (N m); 0 = no limit. Adaptation stops on a saturated axis
    saturation: [0.0, 0.0, 0.0, 0.0]
    # odometry or reference older than this (s, node clock) is not used: no command is published from it
    stale_timeout: 0.5
    # seconds (node clock: sim time in simulation) without odometry or reference after which the watchdog trips: adaptation frozen, watchdog_action commanded
    watchdog_timeout: 0.5
    # while tripped or e-stopped: zero (publish a zero wrench) or hold (publish nothing: the driver keeps its last command)
    watchdog_action: 'zero'
    # reliability this node's loop subscriptions request: reliable, or best_effort (less CPU at high rates, no retransmission; publishers stay reliable) [read-only]
    loop_reliability: 'reliable'
    # odometry whose position moves faster than this (m/s) plus 1 m between samples is rejected as a jump; 0 disables the check
    max_speed: 10.0
    # accepted world frame ids of odometry; *_ned is NED, any other ENU (REP-103), converted on input; the child frame *_frd is FRD, any other FLU, and the wrench is published in the child frame's convention
    odom_frame_ids: ['odom_ned', 'odom']
    # rotate a world-frame law's force (paper, pd) into the body frame before publishing (false: publish it as if it were body-frame, the paper taken literally)
    inertial_to_body: true
