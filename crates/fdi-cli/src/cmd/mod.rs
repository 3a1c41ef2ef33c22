//! One module per subcommand.

mod demo;
mod design;
mod identify;
mod monitor;
mod simulate;
mod stream;
mod synthesize;
mod tracking;

use crate::args::{Cli, Command};

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Identify(a) => identify::run(&a),
        Command::Design(a) => design::run(&a),
        Command::Synthesize(a) => synthesize::run(&a),
        Command::Monitor(a) => monitor::run(&a),
        Command::Demo(a) => demo::run(&a),
    }
}
