# BlueROV2 Heavy (ArduSub "vectored 6DOF" frame): eight Blue Robotics T200 thrusters,
# four horizontal at 45 deg and four vertical. Body frame FRD (x forward, y starboard,
# z down), origin at the centre of gravity. Positions: von Benzon et al. (2022), the
# thruster configuration matrix of their BlueROV2 Heavy model. Limits: the T200 at 16 V
# (Blue Robotics performance chart, 5.25 kgf forward, 4.1 kgf reverse).
# direction: unit vector of the force the thruster gives for a positive setpoint.
name: bluerov2_heavy
dofs: [x, y, z, roll, pitch, yaw]
thrusters:
  - {name: t1, position: [0.156, 0.111, 0.085], direction: [0.7071067811865476, -0.7071067811865476, 0.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t2, position: [0.156, -0.111, 0.085], direction: [0.7071067811865476, 0.7071067811865476, 0.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t3, position: [-0.156, 0.111, 0.085], direction: [-0.7071067811865476, -0.7071067811865476, 0.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t4, position: [-0.156, -0.111, 0.085], direction: [-0.7071067811865476, 0.7071067811865476, 0.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t5, position: [0.12, 0.218, 0.0], direction: [0.0, 0.0, -1.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t6, position: [0.12, -0.218, 0.0], direction: [0.0, 0.0, 1.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t7, position: [-0.12, 0.218, 0.0], direction: [0.0, 0.0, 1.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t8, position: [-0.12, -0.218, 0.0], direction: [0.0, 0.0, -1.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
