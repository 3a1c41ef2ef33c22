//! `fdi`: actuator failure detection from input/output records.
//!
//! The binary parses arguments, reads and writes files, and prints; the work is done by the
//! library crates (`lti`, `imatrix`, `testbeds`).

mod args;
mod cmd;
mod hints;
mod io;
mod plot;
mod progress;
mod report;
mod words;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = args::Cli::parse();
    // The same files with any number of threads.
    lti::threads::deterministic();
    progress::configure(cli.quiet, cli.verbose);
    // Ctrl-C or SIGTERM: remove the temporary files of outputs under way (no destination is
    // ever written before it is complete) and exit with 130.
    let _ = ctrlc::set_handler(|| {
        files::atomic::remove_pending();
        eprintln!("fdi: interrupted; no output file was written");
        std::process::exit(130);
    });
    match cmd::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // A closed pipe (`fdi ... | head`) is not a failure.
            if let Some(io) = err.root_cause().downcast_ref::<std::io::Error>() {
                if io.kind() == std::io::ErrorKind::BrokenPipe {
                    return ExitCode::SUCCESS;
                }
            }
            // Each cause once: library errors name their cause and also return it.
            let chain: &(dyn std::error::Error + 'static) = err.as_ref();
            eprintln!("error: {}", usecases::report::report(chain));
            if let Some(hint) = hints::for_error(&err) {
                eprintln!("hint: {hint}");
            }
            ExitCode::from(2)
        }
    }
}
