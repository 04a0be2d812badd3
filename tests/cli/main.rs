//! One integration binary for the command line: a module per stage on a small harness.

mod bind;
mod calibrate;
mod chain;
mod clips;
mod conventions;
mod fuzz;
mod grasp;
mod harness;
mod hostile;
mod inspect;
mod locate;
mod opencv;
mod readme;
mod reference;
mod robot;
mod rules;
mod sequence;

#[path = "../../examples/gen/generator.rs"]
mod generator;
