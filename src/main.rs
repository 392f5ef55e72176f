//! `suspmu` binary: parses the command line, runs it, prints the error and exits with its
//! documented code (see `suspmu::cli`).
use clap::Parser;

fn main() {
    let cli = suspmu::cli::Cli::parse();
    if let Err(e) = suspmu::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
