//! The per-user run directory: what every hilrig process of one user keeps from everyone else.
//!
//! iceoryx2 keeps node and service records and its event sockets under a root path
//! (`/tmp/iceoryx2` by default, created by whoever comes first, readable by others); hilrig
//! points that root into this directory instead, and keeps there too the domain name of each
//! prefix ([`crate::domain`]) and each running plant's pid record ([`crate::pid_record`]).
//!
//! The directory is `$XDG_RUNTIME_DIR/hilrig` when `XDG_RUNTIME_DIR` is set (a login session's
//! own directory), else `/tmp/hilrig-<uid>`. It is created mode 0700 and, on every use, must be
//! a real directory (not a symlink) owned by this process's effective uid with no group or
//! other permission bits; anything else is refused with [`SetupError::RunDir`], naming the path
//! and its owner, and nothing is started.

use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Why a process cannot set up its shared memory: bad usage or a bad environment, reported
/// with exit code 2 (nothing was started).
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// `HILRIG_IPC_PREFIX` is not a prefix hilrig accepts.
    #[error(
        "HILRIG_IPC_PREFIX='{value}' is not a valid prefix: use 1 to {max} letters, digits, '-' \
         or '_' (it starts the name of every shared-memory file of the rig)",
        max = crate::node::PREFIX_MAX_LEN
    )]
    Prefix {
        /// The value, cut to 80 characters.
        value: String,
    },
    /// The run directory, or a file in it, is not this user's alone.
    #[error("cannot use {path}: {reason}")]
    RunDir {
        /// The directory or file.
        path: PathBuf,
        /// What is wrong with it, and what to do.
        reason: String,
    },
    /// Every fresh domain name tried for the prefix collided with a file of another user.
    #[error(
        "{path} belongs to {owner}, not to this user: shared-memory names of prefix '{prefix}' \
         are taken by someone else (tried {tries} fresh names); choose another HILRIG_IPC_PREFIX"
    )]
    Foreign {
        /// The last colliding file.
        path: PathBuf,
        /// Its owner, e.g. `uid 1001 (mallory)`.
        owner: String,
        /// `HILRIG_IPC_PREFIX`.
        prefix: String,
        /// How many names were tried.
        tries: usize,
    },
}

/// The effective uid of this process.
pub fn euid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// Where the run directory is (it may not exist yet).
pub fn path() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR") {
        Some(dir) if Path::new(&dir).is_absolute() => Path::new(&dir).join("hilrig"),
        _ => PathBuf::from(format!("/tmp/hilrig-{}", euid())),
    }
}

/// The run directory, created mode 0700 if missing and checked to be this user's alone.
pub fn ensure() -> Result<PathBuf, SetupError> {
    let dir = path();
    ensure_dir(&dir)?;
    Ok(dir)
}

/// `dir/name`, created mode 0700 if missing and checked to be this user's alone.
pub fn ensure_subdir(dir: &Path, name: &str) -> Result<PathBuf, SetupError> {
    let sub = dir.join(name);
    ensure_dir(&sub)?;
    Ok(sub)
}

/// Creates `dir` mode 0700 unless it exists, then checks it.
fn ensure_dir(dir: &Path) -> Result<(), SetupError> {
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => {
            return Err(SetupError::RunDir {
                path: dir.to_path_buf(),
                reason: format!("cannot create it: {e}"),
            });
        }
    }
    check_owner_only(dir, true)
}

/// Checks that `path` is a directory (`dir`) or a regular file of this user, not a symlink,
/// with no group or other permission bits.
pub fn check_owner_only(path: &Path, dir: bool) -> Result<(), SetupError> {
    let refuse = |reason: String| SetupError::RunDir {
        path: path.to_path_buf(),
        reason,
    };
    let meta = std::fs::symlink_metadata(path).map_err(|e| refuse(format!("{e}")))?;
    let kind_ok = if dir {
        meta.file_type().is_dir()
    } else {
        meta.file_type().is_file()
    };
    if !kind_ok {
        let want = if dir { "a directory" } else { "a regular file" };
        return Err(refuse(format!(
            "it is not {want} (a symlink or another kind of file, owned by {})",
            owner_name(meta.uid())
        )));
    }
    if meta.uid() != euid() {
        return Err(refuse(format!(
            "it belongs to {}, not to this user ({}): remove it, or set XDG_RUNTIME_DIR to a \
             directory only you can write",
            owner_name(meta.uid()),
            owner_name(euid())
        )));
    }
    let mode = meta.permissions().mode() & 0o777;
    if mode & 0o077 != 0 {
        return Err(refuse(format!(
            "its mode is {mode:04o}: other users could read or change it (it must be {})",
            if dir { "0700" } else { "0600" }
        )));
    }
    Ok(())
}

/// `uid N (name)` from `/etc/passwd`, or `uid N`.
pub fn owner_name(uid: u32) -> String {
    let name = std::fs::read_to_string("/etc/passwd")
        .ok()
        .and_then(|text| {
            text.lines().find_map(|line| {
                let mut fields = line.split(':');
                let name = fields.next()?;
                let id = fields.nth(1)?.parse::<u32>().ok()?;
                (id == uid).then(|| name.to_string())
            })
        });
    match name {
        Some(name) => format!("uid {uid} ({name})"),
        None => format!("uid {uid}"),
    }
}

/// Writes `text` to `path` mode 0600 through a temporary file and a rename, so a reader sees
/// the old or the new content, never a part.
pub fn write_owner_only(path: &Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(&tmp)?;
    file.write_all(text.as_bytes())?;
    drop(file);
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
