//! How a subcommand ends: its exit status and its lines for stderr, printed in one place.

use std::process::ExitCode;

/// What a subcommand says on stderr and the status it exits with: 0 done, 1 failed while it
/// ran, 2 refused its arguments or configuration (nothing was done), 130 interrupted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outcome {
    /// The exit status.
    pub code: u8,
    /// Lines for stderr, each printed after `cadence: `.
    pub notes: Vec<String>,
}

impl Outcome {
    /// Done, saying `notes`.
    pub fn done(notes: impl IntoIterator<Item = String>) -> Outcome {
        Outcome {
            code: 0,
            notes: notes.into_iter().collect(),
        }
    }

    /// Refused before doing anything: exit status 2.
    pub fn refused(why: impl std::fmt::Display) -> Outcome {
        Outcome {
            code: 2,
            notes: vec![why.to_string()],
        }
    }

    /// Failed while it ran: exit status 1.
    pub fn failed(why: impl std::fmt::Display) -> Outcome {
        Outcome {
            code: 1,
            notes: vec![why.to_string()],
        }
    }

    /// Print the notes and exit.
    pub fn exit(self) -> ExitCode {
        for n in &self.notes {
            crate::note!("cadence: {n}");
        }
        ExitCode::from(self.code)
    }
}

/// A command's result on stdout, or its refusal (exit status 2).
pub fn printed(result: Result<String, String>) -> Outcome {
    match result {
        Ok(text) => {
            crate::out!("{text}");
            Outcome::done([])
        }
        Err(e) => Outcome::refused(e),
    }
}
