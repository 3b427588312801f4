# The vehicle of Sahu & Subudhi (2014), Table 1: masses with added mass and the damping of
# the four axes. The paper names no thrusters and no limits: the saturation is the
# controller's own vehicle preset.
profile: 1
name: paper
description: the vehicle of Table 1 of Sahu and Subudhi (2014), no thrusters
model:
  mass: [100.0, 109.0, 125.0, 28.8]
  linear_damping: [10.0, 0.0, 10.0, 1.8]
  quadratic_damping: [222.15, 400.18, 225.76, 11.78]
thrusters: none
saturation: [250.0, 250.0, 250.0, 50.0]
law: slotine-li
gains: auto
adaptation: projection
projection_bounds: [0.4, 2.5]
trajectory:
  max_speed: 0.5
  max_acceleration: 0.2
  max_yaw_rate: 0.5
  max_yaw_acceleration: 0.5
