//! A forward-chaining rule engine for a subset of CLIPS 6.30: the paper's
//! task-level planner (section 3.2, Fig. 5, 6, 8) is a CLIPS knowledge base,
//! and asmplan runs the same .clp files.
//!
//! The modules are layered, each using only those listed before it, so that
//! any one can be read and tested without the ones after it:
//!
//! 1. [`value`] and [`error`]: values and CLIPS's numbered messages, and
//!    [`clib_rand`]: the C library's random numbers, which CLIPS uses;
//! 2. [`lexer`]: text to s-expressions, and [`pretty`]: s-expressions laid
//!    out as CLIPS lays out a construct;
//! 3. [`ast`]: compiled expressions, facts to assert, rule conditions;
//! 4. [`modules`] and [`facts`]: defmodules, templates with their slot
//!    constraints, and the fact-list;
//! 5. [`parser`]: s-expressions to constructs and expressions;
//! 6. [`analysis`]: a rule's conditions as the network's joins and tests;
//! 7. [`network`]: the Rete network's memories and tokens, and
//!    [`alpha_index`]: which of its alpha nodes a new fact visits;
//! 8. [`agenda`], [`focus`] and [`logical`]: activations in strategy order,
//!    the focus stack, and the supports of truth maintenance;
//! 9. [`router`]: the logical names, standard input and files, and
//!    [`textpro`]: the entries of the files `fetch` reads;
//! 10. [`engine`]: the whole, which owns one of each and runs them. Its
//!     children are the matcher (facts through the network), the actions
//!     (evaluation), the built-in functions (one table of names, arity and
//!     function) and the focus and module commands. They are methods on the
//!     engine because a pattern's test and a rule's action may call any
//!     function, a deffunction that asserts included.

pub mod agenda;
pub mod alpha_index;
pub mod analysis;
pub mod ast;
pub mod clib_rand;
pub mod constraints;
pub mod engine;
pub mod error;
pub mod facts;
pub mod focus;
pub mod lexer;
pub mod logical;
pub mod modules;
pub mod network;
pub mod parser;
pub mod pretty;
pub mod router;
pub mod textpro;
pub mod value;

pub use engine::{BufferIo, Engine, Flow, Io, Limits};
pub use error::RuleError;
pub use value::Value;
