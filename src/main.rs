//! `navgate` binary: the CLI only; everything else lives in the library.

fn main() -> std::process::ExitCode {
    navgate::cli::main()
}
