# BlueROV2 Heavy: eight T200 thrusters in the vectored 6-DOF frame (ArduSub), roll and pitch
# held by the vehicle's own autopilot. The nominal model is the 4-DOF part of the project's
# 6-DOF preset (von Benzon et al. 2022): rigid mass plus added mass per axis, and its linear
# and quadratic damping. The saturation is 90 % of what the thrusters give along each axis
# alone (129.7 N surge and sway, 183.4 N heave, 34.6 N m yaw at 16 V).
profile: 1
name: bluerov2-heavy
description: BlueROV2 Heavy (8 x T200, vectored 6-DOF frame), nominal model from von Benzon et al. (2022)
model:
  mass: [19.86, 20.62, 32.18, 0.592]
  linear_damping: [13.7, 0.0, 33.0, 0.0]
  quadratic_damping: [141.0, 217.0, 190.0, 1.5]
thrusters: bluerov2-heavy
saturation: [116.0, 116.0, 165.0, 31.0]
law: slotine-li
gains: auto
adaptation: projection
projection_bounds: [0.4, 2.5]
trajectory:
  max_speed: 0.5
  max_acceleration: 0.2
  max_yaw_rate: 0.5
  max_yaw_acceleration: 0.5
