# C1 (PAKT): reference generator + fully compensated Cartesian impedance (paper Eq. impedance_controller).
# Values: paper appendix table "Baseline-versus-ours comparison", column "Ours".
name: pakt                  # the controller's name (the group option, env keyword controller=)
law: c1                     # the control law the stack runs (c1 | c2 | hilserl)
uses_reference_generator: true  # whether targets pass the jerk/acceleration/velocity-limited reference generator
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]     # K [N/m, Nm/rad]
damping_factors: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]              # zeta, double diagonalization
reference_bandwidth: 30.0                                     # omega [1/s], triple pole at -omega
admittance:
  mass: [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]                        # M_a [kg, kg m^2]
  damping: [100.0, 100.0, 100.0, 20.0, 20.0, 20.0]            # D_a [N s/m, Nm s/rad]
  stiffness: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]                   # K_a
