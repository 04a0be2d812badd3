//! The `asmplan` binary: parse arguments, run, map the outcome to an exit code.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    asmplan::cli::exit_code(asmplan::cli::run(asmplan::cli::Cli::parse()))
}

/// The rule engine allocates a partial match per join step; mimalloc makes
/// that markedly cheaper than the system allocator (sudoku 4x4-p17 runs
/// about a third faster).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
