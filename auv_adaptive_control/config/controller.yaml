# Parameters of controller_node (defaults). Every one is declared with a descriptor:
#   ros2 param describe /auv/controller <name>
/**/controller:
  ros__parameters:
    # adaptive law: paper (Sahu & Subudhi eqs. 9-11, 37) [read-only]
    law: 'paper'
    # adaptation gain Gamma: paper (as printed, only semi-definite), recommended (positive definite) or custom (the gamma parameter)
    gamma_preset: 'paper'
    # diagonal of Gamma for gamma_preset custom, one per estimated parameter
    gamma: [200.0, 10.0, 20.0, 10.0, 20.0, 10.0, 10.0, 10.0]
    # diagonal of K_D (x, y, z, psi), > 0
    k_d: [10.0, 20.0, 50.0, 10.0]
    # diagonal of Lambda (x, y, z, psi), > 0
    lambda: [50.0, 10.0, 20.0, 20.0]
    # nominal parameter vector [m11, d11, m22, d22, m33, d33, m44, d44] that alpha0_fraction scales [read-only]
    alpha_nominal: [100.0, 222.15, 109.0, 400.18, 125.0, 225.76, 28.8, 11.78]
    # initial estimate alpha_hat(0) as a fraction of alpha_nominal [read-only]
    alpha0_fraction: 0.5
    # odometry or reference older than this (s, node clock) is not used: no command is published from it
    stale_timeout: 0.5
    # rotate the law's world-frame force into the body frame before publishing (false: publish it as if it were body-frame, the paper taken literally)
    inertial_to_body: true
