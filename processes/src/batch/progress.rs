//! The progress bar of the commands that run many runs (fault campaigns, sweeps): redrawn in
//! place on a terminal, one line per step otherwise (a log file or a CI console).

/// Show `done` of `total`, with `label` (the step just finished or starting).
pub fn bar(done: usize, total: usize, label: &str, tty: bool) {
    let width = 30;
    let filled = (done * width).checked_div(total).unwrap_or(width);
    let bar = format!(
        "[{}{}] {done:>4}/{total} {label}",
        "#".repeat(filled),
        " ".repeat(width - filled)
    );
    if tty {
        crate::note_part!("\r{bar:<100}");
        if done == total {
            crate::note!();
        }
    } else {
        crate::note!("{bar}");
    }
}
