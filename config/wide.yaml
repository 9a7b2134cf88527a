# The paper's wide steel ribbon (h, w, R) = (0.2, 15, 108) mm: w > w* = 2.3 sqrt(R h), it folds.
# ROS 2 parameter file for the ribbon_actuator node and for `ribbon-sim --config`.
# All values SI. Every key is documented in README.md ("Parameters").
ribbon_actuator:
  ros__parameters:
    ribbon:
      width: 0.015            # w (m)
      thickness: 0.0002        # h (m)
      arch_radius: 0.108      # R (m); the ribbon length is pi R
      young_modulus: 200.0e9    # E (Pa)
      poisson_ratio: 0.3    # nu, in (-1, 0.5]
      density: 7900.0          # rho (kg/m^3)
    model:
      segments: 50             # N segments of the arch between the clamp centres (>= 4)
      gravity: [0.0, 0.0, 0.0] # m/s^2 in the lab frame (x: left to right clamp, z: to the apex)
      ribbon_stretch: auto     # off | quartic | quartic-1mnu | saturating | auto
      bending_stiffness: auto  # rod | plate | auto
    solver:
      tolerance: 1.0e-9        # Newton: last step's largest component (relative to R, rad)
      max_iterations: 200      # Newton iterations per equilibrium
