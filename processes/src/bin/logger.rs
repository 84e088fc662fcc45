//! The logger process: see `cadence::process`.
fn main() -> std::process::ExitCode {
    cadence_processes::process_main(
        cadence::process::run_wall_clock::<cadence::process::logger::LoggerShell>,
    )
}
