# The simulated ribbon actuator's state. Published on `state`.

# The node's clock (sim time in fast mode).
builtin_interfaces/Time stamp
# Stage angles, setpoints (rad) and speeds (rad/s), PHYSICS.md convention.
float64 phi_left
float64 phi_right
float64 setpoint_left
float64 setpoint_right
float64 speed_left
float64 speed_right
# Stage torques tau_i = dE/dphi_i (N m).
float64 torque_left
float64 torque_right
# y(s = 0) (m).
float64 y0
# Energies (J): elastic total, its terms, gravity, kinetic.
float64 elastic_energy
float64 stretch_energy
float64 bend_energy
float64 twist_energy
float64 ribbon_stretch_energy
float64 gravity_energy
float64 kinetic_energy
# Stability of the equilibrium (quasi-static mode): negative eigenvalues of the free-DOF
# Hessian and the lowest eigenvalue of H v = lambda M v (1/s^2). In dynamic mode: -1 and 0.
int32 negative_eigenvalues
float64 lowest_eigenvalue
# Predicted stage travel to the next snap along the current direction (rad); -1 if unknown.
float64 distance_to_snap
# Closest approach of the centerline to itself (parts more than 3 w apart along it), over w;
# and whether two cross-sections are closer than h: self-contact, which the model does not
# resolve (the ribbon would pass through itself). Updated every 10 ms of sim time; -1 and
# false until first computed.
float64 min_distance_over_w
bool self_contact
# "quasi-static" or "dynamic".
string mode
# The energy terms in use.
string[] active_terms
# Simulated time (s) and simulated time per wall time (1).
float64 sim_time
float64 real_time_factor
# Commands rejected (non-finite, wrong length, beyond limits) and dynamic steps retried.
uint64 rejected_commands
uint64 solver_retries
