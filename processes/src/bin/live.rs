//! The live-view process: see `cadence::process::live`.
fn main() -> std::process::ExitCode {
    cadence_processes::process_main(
        cadence::process::run_wall_clock::<cadence::process::live::LiveShell>,
    )
}
