//! The ROS 2 adapter: message mirrors, command-line arguments, and the node. The simulation
//! core does not depend on this module.

pub mod args;
pub mod msg;
pub mod node;
