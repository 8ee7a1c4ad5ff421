# Open differential: equal torque to both wheels (thesis Eq 4.21), T_bias = 0.
type: open
