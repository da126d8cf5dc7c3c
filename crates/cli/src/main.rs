//! `cg`: the command line of the toolkit. A thin layer: parse the flags,
//! turn them into a validated configuration, call the library crates, report.
//! One module per subcommand under `cmd/`.

mod args;
mod cmd;
mod error;
mod plot;
mod progress;
mod signals;

use std::process::ExitCode;

use clap::Parser;

use crate::args::{Cli, Command};
use crate::error::CliError;

fn main() -> ExitCode {
    // A closed pipe (`cg ... | head`) ends the output, not in a panic; any
    // other panic is a bug in cg, said in one line without a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("unknown panic");
        if msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        let at = info
            .location()
            .map_or(String::new(), |l| format!(" at {}:{}", l.file(), l.line()));
        eprintln!("internal error in cg (please report it): {msg}{at}");
    }));
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // a path or an excerpt may hold terminal control sequences
            eprintln!("error: {}", cg_model::excerpt::printable(&e.to_string()));
            ExitCode::from(e.exit_code())
        }
    }
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Run(a) => cmd::run::run(a),
        Command::Contact(a) => cmd::contact::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::Profile(a) => cmd::profile::run(a),
        Command::Layers(a) => cmd::layers::run(a),
        Command::Analyse(a) => cmd::analyse::run(a),
        Command::Fit(a) => cmd::fit::run(a),
        Command::Check(a) => cmd::check::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Export(a) => cmd::export::run(a),
        Command::Import(args::ImportCommand::Lammps(a)) => cmd::import::lammps(a),
        Command::Import(args::ImportCommand::Mercury(a)) => cmd::import::mercury(a),
        Command::Plot(a) => cmd::plot::run(a),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Paper(args::PaperCommand::Plan(a)) => cmd::paper::plan(a),
        Command::Paper(args::PaperCommand::Run(a)) => cmd::paper::run(a),
        Command::Paper(args::PaperCommand::Figures(a)) => cmd::paper::figures(a),
        Command::Study(args::StudyCommand::Timestep(a)) => cmd::study::timestep(a),
        Command::Study(args::StudyCommand::Width(a)) => cmd::study::width(a),
    }
}
