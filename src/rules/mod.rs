//! A forward-chaining rule engine for a subset of CLIPS 6.30: the paper's
//! task-level planner (section 3.2, Fig. 5, 6, 8) is a CLIPS knowledge base,
//! and asmplan runs the same .clp files. Split the way CLIPS splits its
//! work: reading (lexer, parser), rule analysis, the Rete network and its
//! matcher, the agenda, and the engine with its actions and functions.

pub mod actions;
pub mod agenda;
pub mod analysis;
pub mod engine;
pub mod error;
pub mod facts;
pub mod focus;
pub mod functions;
pub mod lexer;
pub mod logical;
pub mod matcher;
pub mod modules;
pub mod network;
pub mod parser;
pub mod value;

pub use engine::{BufferIo, Engine, Flow, Io, Limits};
pub use error::RuleError;
pub use value::Value;
