//! The Zenoh bridge process: see `cadence::process::bridge`.
fn main() -> std::process::ExitCode {
    cadence_processes::process_main(
        cadence::process::run_wall_clock::<cadence::process::bridge::BridgeShell>,
    )
}
