use clap::Parser;

fn main() -> std::process::ExitCode {
    cobuild::main_with(cobuild::cli::Cli::parse())
}
