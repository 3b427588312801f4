"""Identification of a vehicle's body-frame 4-DOF model from a recorded dive (``auv-bag
identify``) and closed-loop what-if runs of a controller on a vehicle profile's model
(``auv-bag whatif``). The maths is pure numpy (filtering, least squares, excitation,
validation); bag reading and the command line sit in their own modules."""
