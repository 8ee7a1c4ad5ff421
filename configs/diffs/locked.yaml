# Locked axle (spool). The optimisers either use this very stiff clutch law,
# T_bias = -capacity * tanh(dw / 0.05 rad/s), or impose omega_left = omega_right exactly
# (DiffModel.is_locked). See docs/differential.md.
type: locked
capacity: 1.0e5            # Nm (lsd-ocp default: |dw| < 2e-3 rad/s for a 3 kNm bias)
