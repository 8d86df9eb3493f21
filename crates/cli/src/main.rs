//! `sarcoach`: the command line; see the library `sarcoach_cli`.

fn main() -> std::process::ExitCode {
    sarcoach_cli::main()
}
