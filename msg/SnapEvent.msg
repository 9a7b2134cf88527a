# A snap of the ribbon: the loss of its stable equilibrium and the motion to the next one.
# Published on `snap_events` (reliable, transient local) when the snap is over: the motion
# has settled, or the stages crossed the next fold first. While it is under way,
# RibbonState.snapping is true.

# Time of the onset: when the stages crossed the fold of the followed equilibrium (the node's
# clock: sim time in fast mode).
builtin_interfaces/Time stamp
# Snaps since the start or the last reset, from 1.
uint32 sequence
# Stage angles at the onset: the fold, located to 0.01 deg (rad, docs/conventions.md).
float64 phi_left
float64 phi_right
# y(s = 0) of the equilibrium at the fold and of the one the snap lands on, at the onset (m).
float64 y0_before
float64 y0_after
# Elastic energy released, before minus after (J).
float64 energy_released
# Peak kinetic energy during the snap (J).
float64 peak_kinetic_energy
# Onset to the end of the snap (s), and the same over the bending time t_b.
float64 duration
float64 duration_over_tb
# Onset to the midpoint passing through the ribbon's plane (s); -1 if it did not pass.
float64 transit_time
# "flip" (turned inside out), "m-shape" (into the M-shape: the sides inside out, the middle
# not), "fold" (not inside out, the twist at the clamps), "other", or "returned" (the stages
# came back across the fold before the ribbon left its equilibrium: no snap happened).
string kind
# How the record ended: "settled" (the motion settled), "next-snap" (the stages crossed the
# next fold first) or "unfinished" (still under way at a reset of the node).
string end
