# A 4-DOF vectored layout (surge, sway, heave, yaw), like the standard six-thruster
# BlueROV2: the four horizontal T200 of the Heavy frame at 45 deg and two vertical
# thrusters on the lateral axis through the centre of gravity. Roll and pitch are left to
# the vehicle's own righting moment. Body frame FRD, origin at the centre of gravity.
# The vertical thrusters' positions are chosen for this layout, not measured.
name: vectored4
dofs: [x, y, z, yaw]
thrusters:
  - {name: t1, position: [0.156, 0.111, 0.085], direction: [0.7071067811865476, -0.7071067811865476, 0.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t2, position: [0.156, -0.111, 0.085], direction: [0.7071067811865476, 0.7071067811865476, 0.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t3, position: [-0.156, 0.111, 0.085], direction: [-0.7071067811865476, -0.7071067811865476, 0.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t4, position: [-0.156, -0.111, 0.085], direction: [-0.7071067811865476, 0.7071067811865476, 0.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t5, position: [0.0, 0.218, 0.0], direction: [0.0, 0.0, 1.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
  - {name: t6, position: [0.0, -0.218, 0.0], direction: [0.0, 0.0, 1.0],
     max_forward: 51.5, max_reverse: 40.2, dead_band: 0.2}
