# The simulated ribbon actuator's state. Published on `state`.

# The node's clock (sim time in fast mode).
builtin_interfaces/Time stamp
# Stage angles, setpoints (rad) and speeds (rad/s), docs/conventions.md.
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
# A snap under way: true from its onset (the stages crossing a fold of the followed
# equilibrium) until its SnapEvent is published; the stage angles of the onset (rad; 0 when
# none). The node publishes the state of the control step in which a snap begins at once.
bool snapping
float64 snap_onset_left
float64 snap_onset_right
# Predicted stage travel (rad) to the next fold of the equilibrium the ribbon is on: along
# the line from the stage angles to the setpoints (at rest: along the last motion), and for
# each stage turned alone, the other held, in its positive and its negative direction.
# Computed by continuation of the equilibrium on a thread of its own, exact to 0.01 deg when
# it was computed; -1 where no fold lies within half a turn, or not yet known.
float64 distance_to_snap
float64 margin_left_positive
float64 margin_left_negative
float64 margin_right_positive
float64 margin_right_negative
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
# Simulated time (s), and simulated time per wall time over the last second (1; in
# realtime mode 1 while the simulation keeps up, below 1 when it falls behind).
float64 sim_time
float64 real_time_factor
# Commands rejected (non-finite, wrong length, beyond limits) and dynamic steps retried.
uint64 rejected_commands
uint64 solver_retries
# Realtime mode: control periods published after their end (late: docs/node.md).
uint64 overruns
