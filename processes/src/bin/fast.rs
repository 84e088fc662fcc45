//! The fast process: see `cadence::process`.
fn main() -> std::process::ExitCode {
    cadence_processes::process_main(
        cadence::process::run_control::<cadence::process::fast::FastShell>,
    )
}
