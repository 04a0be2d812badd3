//! asmplan: robotic assembly planning after Mishra et al. (2018), "Development of a
//! Flexible Assembly System Using Industrial Robot with Machine Vision Guidance and
//! Dexterous Multi-finger Gripper".
//!
//! Core modules are pure (typed values in, typed values out); [`cli`] does all I/O.

pub mod bind;
pub mod cli;
pub mod gripper;
pub mod plot;
pub mod product;
pub mod report;
pub mod robot;
pub mod rules;
pub mod schema;
pub mod sequence;
pub mod spanned;
pub mod taskplan;
pub mod vision;
pub mod vocabulary;
