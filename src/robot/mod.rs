//! The robot stage (section 3.4.2, Fig. 17, 20, 22): the bound program on a six-axis
//! arm — the Yaskawa Motoman MH5 of the paper, built in.
//!
//! - [`model`]: the arm as a URDF-style chain of joints, forward kinematics;
//! - [`ik`]: the closed-form inverse kinematics, all branches;
//! - [`solver`]: the closed form, or damped least squares for other arms;
//! - [`urdf`]: an arm from a URDF file;
//! - [`cell`]: cell.toml, where the robot stands and what it holds;
//! - [`timing`]: trapezoidal velocity profiles;
//! - [`motion`]: the program as timed, checked motions;
//! - [`document`]: the robot.json document.

pub mod cell;
pub mod document;
pub mod draw;
pub mod export;
pub mod ik;
pub mod model;
pub mod motion;
pub mod solver;
pub mod timing;
pub mod urdf;
