//! The `asmplan` binary: parse arguments, run, map the outcome to an exit code.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    asmplan::cli::exit_code(asmplan::cli::run(asmplan::cli::Cli::parse()))
}

/// The rule engine allocates a partial match per join step; mimalloc makes
/// that markedly cheaper than the system allocator (sudoku 4x4-p17 runs
/// about a third faster). Built with `no_thp`: with transparent huge pages on
/// madvise, a fresh process's faults sometimes compacted memory for them, and
/// `asmplan locate` on the bench scene took 0.8–1.3 s instead of 0.35 s in
/// three of six runs (nearly all of it system time); without, 0.34–0.37 s.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
