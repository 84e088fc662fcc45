//! `cadence`: the launcher's command line (`cadence_processes::cli`).
fn main() -> std::process::ExitCode {
    cadence_processes::cli::main()
}
