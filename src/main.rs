//! The `asmplan` binary: parse arguments, run, map the outcome to an exit code.

use std::process::ExitCode;

use clap::Parser;

/// The stack of the thread that runs a command of the rule engine (the others run on
/// the main thread: starting this one costs about a millisecond). The engine recurses
/// once per level of expression nesting and deffunction call, up to
/// `rules::engine`'s `MAX_EVAL_DEPTH` levels of about 2.5 KB each; only the pages a
/// command touches are ever committed.
const STACK_BYTES: usize = 512 << 20;

fn main() -> ExitCode {
    // A panic anywhere, a worker thread included, ends the process at once with an
    // error (exit 101) instead of leaving the other threads waiting for it.
    std::panic::set_hook(Box::new(|info| {
        eprintln!(
            "asmplan: internal error: {info}\n\
             asmplan: this is a bug in asmplan; please report it with the command that caused it"
        );
        std::process::exit(101);
    }));
    let cli = asmplan::cli::Cli::parse();
    if !cli.command.runs_rules() {
        return asmplan::cli::exit_code(asmplan::cli::run(cli));
    }
    let command = std::thread::Builder::new()
        .name("asmplan".into())
        .stack_size(STACK_BYTES)
        .spawn(move || asmplan::cli::run(cli));
    match command {
        Ok(handle) => match handle.join() {
            Ok(result) => asmplan::cli::exit_code(result),
            Err(_) => ExitCode::from(101),
        },
        Err(e) => {
            eprintln!("asmplan: cannot start the command's thread: {e}");
            ExitCode::from(1)
        }
    }
}

/// The rule engine allocates a partial match per join step; mimalloc makes that
/// markedly cheaper than the system allocator. Built with `no_thp`: with transparent
/// huge pages on madvise, a fresh process's faults sometimes compact memory for them,
/// which made short commands several times slower.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
