//! The command line: clap definitions, one file per subcommand. All file I/O lives here.
//!
//! Exit codes: 0 done; 1 input or runtime error; 2 usage error (clap);
//! 3 a requested part was not found or an inspection failed (later stages).

pub mod args;
pub mod bind;
pub mod calibrate;
pub mod demo;
pub mod grasp;
pub mod image_io;
pub mod inspect;
pub mod io;
pub mod locate;
pub mod raster;
pub mod report;
pub mod robot;
pub mod rules;
pub mod schema;
pub mod sequence;
pub mod taskplan;

use std::process::ExitCode;

use anyhow::Context;
use clap::{CommandFactory, Parser, Subcommand};

/// Robotic assembly planning after Mishra et al. (2018): optimal assembly sequences
/// by a sexual genetic algorithm, proven by an exact solver; task plans from a CLIPS
/// knowledge base; and the tendon-driven gripper, simulated.
#[derive(Debug, Parser)]
#[command(
    name = "asmplan",
    version,
    about,
    long_about = None,
    after_help = "Exit codes: 0 done; 1 bad input or a runtime error; 2 a usage error; \
                  3 a part not found or an inspection failed.\n\
                  The conventions and every file format are described in docs/cli.md and \
                  docs/formats.md of asmplan's repository; `asmplan schema list` names \
                  the JSON Schemas."
)]
pub struct Cli {
    /// Worker threads for parallel runs (0 = one per core; at most four per core).
    /// Results never depend on it.
    #[arg(long, global = true, default_value_t = 0, value_parser = args::threads, help_heading = "Global options")]
    pub threads: usize,

    /// Print nothing on stderr but errors (no progress bar, no summary).
    #[arg(long, short, global = true, help_heading = "Global options")]
    pub quiet: bool,

    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The optimal assembly sequence of a product (Eq. 1–8): SGA, the paper's GA/SGA, or exact.
    Sequence(sequence::SequenceArgs),
    /// The robot task-level plan of a sequence (Fig. 8), from a CLIPS knowledge base.
    Taskplan(taskplan::TaskplanArgs),
    /// Simulate the tendon-driven finger or three-finger hand closing on an object (Eq. 9–23).
    Grasp(grasp::GraspArgs),
    /// Fit the camera's pixel → world homography from four or more point pairs.
    Calibrate(calibrate::CalibrateArgs),
    /// Find every part in a bin image: position, angle, scale, score (Table 4).
    Locate(locate::LocateArgs),
    /// Compare an assembly stage with its stored correct image (exit 3: part missing).
    Inspect(inspect::InspectArgs),
    /// Bind the task plan to the located parts and the fixture: the robot program (exit 3: part missing).
    Bind(bind::BindArgs),
    /// The program on the robot (the Yaskawa MH5): reach, joint angles, cycle time, a job (exit 3: unreachable).
    Robot(robot::RobotArgs),
    /// Run CLIPS batch files (constructs and commands) like `clips -f2`.
    Rules(rules::RulesArgs),
    /// Write DIR/report.html, one self-contained page over the stage outputs in DIR.
    Report(report::ReportArgs),
    /// Run the stages on the built-in example and write every file into a folder.
    Demo(demo::DemoArgs),
    /// Print the JSON Schema of a stage's document (the same as docs/schema/).
    Schema(schema::SchemaArgs),
    /// Print a shell completion script: `asmplan completions bash > /etc/bash_completion.d/asmplan`.
    Completions(CompletionsArgs),
    /// Print the manual page (roff): `asmplan man > asmplan.1; man ./asmplan.1`.
    Man,
}

#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    pub shell: clap_complete::Shell,
}

impl Command {
    /// Whether the command runs the rule engine, which needs a deep stack.
    pub fn runs_rules(&self) -> bool {
        matches!(
            self,
            Command::Rules(_) | Command::Taskplan(_) | Command::Demo(_)
        )
    }
}

/// An error that carries its own exit code (3 for "not found"; 1 otherwise).
#[derive(Debug)]
pub struct Exit {
    pub code: u8,
    pub message: String,
}

impl std::fmt::Display for Exit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Exit {}

/// Runs a parsed command line.
///
/// # Errors
/// Any input or runtime error, with its context chain.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    // A global pool may only be built once per process; tests call `run`
    // repeatedly. Building one starts its threads, so the default (one per
    // core) is left to rayon, which starts them on first use: single-threaded
    // commands such as `rules` then start no threads at all.
    if cli.threads != 0 {
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(cli.threads)
            .build_global();
    }
    match cli.command {
        Command::Sequence(args) => sequence::run(&args, cli.quiet),
        Command::Taskplan(args) => taskplan::run(&args),
        Command::Rules(args) => rules::run(&args),
        Command::Grasp(args) => grasp::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Inspect(args) => inspect::run(&args, cli.quiet),
        Command::Locate(args) => locate::run(&args),
        Command::Bind(args) => bind::run(&args),
        Command::Robot(args) => robot::run(&args),
        Command::Report(args) => report::run(&args, cli.quiet),
        Command::Demo(args) => demo::run(&args, cli.quiet),
        Command::Schema(args) => schema::run(&args),
        Command::Completions(args) => {
            let mut out = Vec::new();
            clap_complete::generate(args.shell, &mut Cli::command(), "asmplan", &mut out);
            io::write_output(None, &out)
        }
        Command::Man => {
            let mut out = Vec::new();
            clap_mangen::Man::new(Cli::command())
                .render(&mut out)
                .context("rendering the manual page")?;
            io::write_output(None, &out)
        }
    }
}

/// Prints an error once, with its causes, and maps it to the exit code.
pub fn exit_code(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            if io::is_broken_pipe(&err) {
                return ExitCode::SUCCESS;
            }
            eprintln!("asmplan: {err:#}");
            let code = err.downcast_ref::<Exit>().map_or(1, |e| e.code);
            ExitCode::from(code)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }
}
