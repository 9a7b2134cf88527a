# The paper's elastomer ribbon (h, w, R) = (1, 4, 76) mm, E = 20 MPa (Fig. 4d,e), with its
# bending plane vertical under gravity: R/l_g = 1.42 (l_g = (E h^2/(12 rho g))^(1/3)). With
# the plate's bending stiffness it goes through the M-shape (117.5 deg) and flips at 153 deg,
# the paper's "phi* ≈ 150 deg at R/l_g ≈ 1.3" (1.29 with the plate's D); the rod's stiffness
# gives 167 deg (README, "Gravity").
# ROS 2 parameter file for the ribbon_actuator node and for `ribbon-sim --config`.
# All values SI. Every key is documented in README.md ("Parameters").
ribbon_actuator:
  ros__parameters:
    ribbon:
      width: 0.004            # w (m)
      thickness: 0.001        # h (m)
      arch_radius: 0.076      # R (m); the ribbon length is pi R
      young_modulus: 20.0e6    # E (Pa)
      poisson_ratio: 0.5    # nu, in (-1, 0.5]
      density: 1100.0          # rho (kg/m^3)
    model:
      segments: 50             # N segments of the arch between the clamp centres (>= 4)
      gravity: [0.0, 0.0, -9.81] # m/s^2 in the lab frame (x: left to right clamp, z: to the apex)
      bending_stiffness: plate # rod | plate | auto
      ribbon_stretch: auto     # off | quartic | quartic-1mnu | saturating | auto
    solver:
      tolerance: 1.0e-9        # Newton: last step's largest component (relative to R, rad)
      max_iterations: 200      # Newton iterations per equilibrium
