//! `suspmu` binary: parses the command line, runs it, prints the error with its chain of
//! causes (`error: …`, then one `caused by: …` line per cause not already in the message)
//! and exits with its documented code (see `suspmu::cli`).
use clap::Parser;

fn main() {
    let cli = suspmu::cli::Cli::parse();
    if let Err(e) = suspmu::cli::run(cli) {
        let mut lines = e.chain().into_iter();
        if let Some(first) = lines.next() {
            eprintln!("error: {first}");
        }
        for cause in lines {
            eprintln!("caused by: {cause}");
        }
        std::process::exit(e.exit_code());
    }
}
