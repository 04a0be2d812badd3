//! A forward-chaining rule engine for a subset of CLIPS 6.30: the paper's
//! task-level planner (section 3.2, Fig. 5, 6, 8) is a CLIPS knowledge base,
//! and asmplan runs the same .clp files. Split the way CLIPS splits its
//! work: reading ([`lexer`], [`parser`]), values ([`value`]) and errors
//! ([`error`]), rule analysis ([`analysis`]), templates and facts ([`facts`]),
//! the Rete network ([`network`]) and its [`matcher`], the [`agenda`], modules
//! ([`modules`]) and the focus stack ([`focus`]), truth maintenance
//! ([`logical`]), and the [`engine`] with its [`actions`] and [`functions`].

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
