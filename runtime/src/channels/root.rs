//! Where this user's iceoryx2 files live, and who may touch them.
//!
//! iceoryx2 keeps its management files (nodes, services) under one root directory. Its default,
//! `/tmp/iceoryx2`, is shared by every user: the first one creates it with mode 0750 and every
//! other user's node then fails. Cadence gives each user a root of their own: the session's
//! `$XDG_RUNTIME_DIR/cadence-iceoryx2` when the session has one that this user owns (mode 0700
//! by the XDG standard), else `/tmp/cadence-iceoryx2-<uid>`. The root is created with mode 0700
//! and refused when it is a link, another user's, or open to others, so nobody else can read,
//! plant or remove files in it. Shared memory itself lives in `/dev/shm`, shared by all; there
//! the run's files are this user's and mode 0600 (see [`seal_run_files`]).

use super::ChannelError;
use std::os::unix::fs::{MetadataExt as _, PermissionsExt as _};
use std::path::{Path, PathBuf};

/// This process's effective user id.
pub fn current_uid() -> u32 {
    // SAFETY: geteuid(2) has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// True if `path` (not followed) belongs to this user.
pub fn owned_by_me(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| m.uid() == current_uid())
}

/// This user's iceoryx2 root (see the module docs). Every process of a run computes the same
/// one: they share the user and the environment.
pub fn ipc_root() -> PathBuf {
    if let Some(dir) = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        let ours = std::fs::symlink_metadata(&dir)
            .is_ok_and(|m| m.is_dir() && m.uid() == current_uid() && m.mode() & 0o077 == 0);
        if dir.is_absolute() && ours {
            return dir.join("cadence-iceoryx2");
        }
    }
    PathBuf::from(format!("/tmp/cadence-iceoryx2-{}", current_uid()))
}

/// Make this user's root, or check the one there: a directory (no link), this user's, closed
/// to others. A root of this user's that is open to others is closed (chmod 0700).
pub fn ensure_ipc_root() -> Result<PathBuf, ChannelError> {
    let root = ipc_root();
    let refuse = |why: String| ChannelError::Root {
        path: root.display().to_string(),
        why,
    };
    match std::fs::symlink_metadata(&root) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            use std::os::unix::fs::DirBuilderExt as _;
            match std::fs::DirBuilder::new().mode(0o700).create(&root) {
                Ok(()) => {}
                // Another process of the run made it meanwhile: it is checked below.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(refuse(format!("cannot create it: {e}"))),
            }
        }
        Err(e) => return Err(refuse(e.to_string())),
        Ok(_) => {}
    }
    let m = std::fs::symlink_metadata(&root).map_err(|e| refuse(e.to_string()))?;
    if m.file_type().is_symlink() || !m.is_dir() {
        return Err(refuse(
            "it is not a directory (a link or a file): refused".into(),
        ));
    }
    if m.uid() != current_uid() {
        return Err(refuse(format!(
            "it belongs to uid {}, not to this user (uid {}): refused; remove it, or set \
             XDG_RUNTIME_DIR to a directory of your own",
            m.uid(),
            current_uid()
        )));
    }
    if m.mode() & 0o077 != 0 {
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o700))
            .map_err(|e| refuse(format!("cannot close it to others: {e}")))?;
    }
    Ok(root)
}

/// Close every file of the run that this user owns to everybody else (mode 0600). iceoryx2
/// 0.10 creates one segment per prefix, `…node.<version>.global_mgmt` in `/dev/shm`, with mode
/// 0666 and no setting to change it (`GlobalManagementSegment::open_or_create` asks for global
/// access); the launcher calls this right after its node made that segment and before any
/// other process of the run starts. Returns the files it changed.
pub fn seal_run_files(run_id: u64) -> Vec<PathBuf> {
    let mut sealed = Vec::new();
    for f in super::resource_files(Some(run_id)) {
        let Ok(m) = std::fs::symlink_metadata(&f) else {
            continue;
        };
        if m.is_file()
            && m.mode() & 0o077 != 0
            && std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600)).is_ok()
        {
            sealed.push(f);
        }
    }
    sealed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_root_is_this_users_and_closed_to_others() {
        let root = ensure_ipc_root().unwrap();
        assert_eq!(root, ipc_root());
        let m = std::fs::symlink_metadata(&root).unwrap();
        assert!(m.is_dir());
        assert_eq!(m.uid(), current_uid());
        assert_eq!(m.mode() & 0o077, 0, "mode {:o}", m.mode());
        assert!(owned_by_me(&root));
        assert!(!owned_by_me(Path::new("/nonexistent/cadence")));
    }
}
