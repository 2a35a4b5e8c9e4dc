//! A prefix's domain: the iceoryx2 prefix its processes really use, `<HILRIG_IPC_PREFIX><token>_`,
//! with a random token that a rig's first process picks and the others read.
//!
//! Why: `/dev/shm` is one flat directory every user can write, and iceoryx2's file names follow
//! from the prefix. With the bare prefix, another user who creates a file of that name first
//! (iceoryx2's node counter, say) stops every run of the prefix. The token is fresh whenever a
//! prefix has no live process, so nobody can know the names of a run before it starts; a token
//! whose names another user has taken is never used (a fresh one is drawn).
//!
//! The token of each prefix is kept in the run directory ([`crate::rundir`], 0700), in
//! `domains/<HILRIG_IPC_PREFIX>`; picking or retiring it happens under an `flock` on
//! `domains/.lock`, together with the creation of the caller's node, so two processes starting
//! at once agree on one token.
//!
//! iceoryx2 creates its node counter (`<prefix><hash>_node.<version>.global_mgmt`) readable and
//! writable by every user; [`check_node_counter`] makes it owner-only after every node creation
//! (another user could open it in the moment between the two).

use crate::rundir::{self, SetupError};
use anyhow::{Context, Result};
use iceoryx2::prelude::*;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// How many fresh tokens are tried before a prefix is given up as taken.
const TOKEN_TRIES: usize = 8;

/// Where iceoryx2 keeps shared memory (POSIX `shm_open` names).
pub const SHM_DIR: &str = "/dev/shm";

/// The version part of iceoryx2's node-counter name; must match the pinned iceoryx2.
const ICEORYX2_VERSION: &str = "0_10_0";

/// Holds the domains lock of the run directory until dropped.
pub(crate) struct Lock {
    _file: std::fs::File,
}

/// Takes the domains lock of `run_dir` (blocking; held only while a process picks its token and
/// creates its node, or retires an idle domain).
pub(crate) fn lock(run_dir: &Path) -> Result<Lock, SetupError> {
    use std::os::fd::AsRawFd;
    use std::os::unix::fs::OpenOptionsExt;
    let dir = rundir::ensure_subdir(run_dir, "domains")?;
    let path = dir.join(".lock");
    let io = |e: std::io::Error| SetupError::RunDir {
        path: path.clone(),
        reason: format!("cannot lock it: {e}"),
    };
    let file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .open(&path)
        .map_err(io)?;
    rundir::check_owner_only(&path, false)?;
    // SAFETY: flock on a file descriptor we own; no memory effects.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) } != 0 {
        return Err(io(std::io::Error::last_os_error()));
    }
    Ok(Lock { _file: file })
}

/// The token file of `prefix`.
fn token_path(run_dir: &Path, prefix: &str) -> PathBuf {
    run_dir.join("domains").join(prefix)
}

/// The token recorded for `prefix`, if any (a file that is not this user's alone is refused).
pub(crate) fn read_token(run_dir: &Path, prefix: &str) -> Result<Option<String>, SetupError> {
    let path = token_path(run_dir, prefix);
    match std::fs::symlink_metadata(&path) {
        Err(_) => return Ok(None),
        Ok(_) => rundir::check_owner_only(&path, false)?,
    }
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let token = text.trim();
    let valid = token.len() == 8 && token.bytes().all(|b| b.is_ascii_hexdigit());
    Ok(valid.then(|| token.to_string()))
}

/// Records `token` for `prefix`.
pub(crate) fn write_token(run_dir: &Path, prefix: &str, token: &str) -> Result<(), SetupError> {
    let path = token_path(run_dir, prefix);
    rundir::write_owner_only(&path, &format!("{token}\n")).map_err(|e| SetupError::RunDir {
        path,
        reason: format!("cannot write it: {e}"),
    })
}

/// Forgets the token of `prefix` (its domain has no live process left).
pub(crate) fn remove_token(run_dir: &Path, prefix: &str) {
    let _ = std::fs::remove_file(token_path(run_dir, prefix));
}

/// A fresh random token: 8 hex digits from the kernel's random source.
pub(crate) fn fresh_token() -> Result<String> {
    let mut bytes = [0u8; 4];
    // SAFETY: getrandom writes at most `len` bytes into the buffer we pass.
    let n = unsafe { libc::getrandom(bytes.as_mut_ptr().cast(), bytes.len(), 0) };
    anyhow::ensure!(
        n == bytes.len() as isize,
        "getrandom failed: {}",
        std::io::Error::last_os_error()
    );
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The iceoryx2 prefix of `prefix`'s domain with `token`.
pub(crate) fn iceoryx2_prefix(prefix: &str, token: &str) -> String {
    format!("{prefix}{token}_")
}

/// The iceoryx2 config of the domain `iox_prefix`, with its root path in the run directory:
/// defaults, dead-node cleanup on. Passed explicitly so no `config/iceoryx2.toml` in the
/// working directory is ever read.
pub(crate) fn config(run_dir: &Path, iox_prefix: &str) -> Result<Config> {
    let mut config = Config::default();
    config.global.prefix = FileName::new(iox_prefix.as_bytes())
        .map_err(|e| anyhow::anyhow!("'{iox_prefix}' is not an iceoryx2 prefix: {e:?}"))?;
    let root = run_dir.join("iox2");
    let root_text = root
        .to_str()
        .context("the run directory's path is not UTF-8")?;
    let root_path = iceoryx2::prelude::Path::new(root_text.as_bytes())
        .map_err(|e| anyhow::anyhow!("'{root_text}' is not an iceoryx2 root path: {e:?}"))?;
    config.global.set_root_path(&root_path);
    config.global.node.cleanup_dead_nodes_on_creation = true;
    config.global.node.cleanup_dead_nodes_on_destruction = true;
    config.global.service.cleanup_dead_nodes_on_open = true;
    Ok(config)
}

/// Whose a shared-memory file is.
pub(crate) enum Counter {
    /// The counter is this user's, mode 0600.
    Ours,
    /// Another user's file has the counter's name.
    Foreign {
        /// The file.
        path: PathBuf,
        /// Its owner.
        owner: String,
    },
}

/// Whether the shared-memory file `path` is ours (then made 0600) or another user's.
fn owner_only_or_foreign(path: &Path) -> Result<Counter> {
    use std::os::unix::fs::PermissionsExt;
    let meta = std::fs::symlink_metadata(path)
        .with_context(|| format!("cannot read the owner of {}", path.display()))?;
    if meta.uid() != rundir::euid() || !meta.file_type().is_file() {
        return Ok(Counter::Foreign {
            path: path.to_path_buf(),
            owner: rundir::owner_name(meta.uid()),
        });
    }
    if meta.mode() & 0o077 != 0 {
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600))
            .with_context(|| format!("cannot make {} owner-only", path.display()))?;
    }
    Ok(Counter::Ours)
}

/// After a node was created: iceoryx2's node counter of the domain (which it makes 0666) is
/// made owner-only; one of another user is refused.
pub(crate) fn check_node_counter(config: &Config) -> Result<()> {
    let prefix = config.global.prefix.to_string();
    let tail = format!(
        "node.{ICEORYX2_VERSION}{}",
        config.global.node.global_mgmt_suffix
    );
    let entries = std::fs::read_dir(SHM_DIR).with_context(|| format!("cannot list {SHM_DIR}"))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        if name.starts_with(&prefix)
            && name.ends_with(&tail)
            && let Counter::Foreign { path, owner } = owner_only_or_foreign(&entry.path())?
        {
            anyhow::bail!("{} belongs to {owner}, not to this user", path.display())
        }
    }
    Ok(())
}

/// Every file in `/dev/shm` of the domain `iox_prefix` that is not this user's (its path and
/// owner).
pub(crate) fn foreign_files(iox_prefix: &str) -> Vec<(PathBuf, String)> {
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return Vec::new();
    };
    let me = rundir::euid();
    entries
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(iox_prefix))
        .filter_map(|e| {
            let uid = e.metadata().ok()?.uid();
            (uid != me).then(|| (e.path(), rundir::owner_name(uid)))
        })
        .collect()
}

/// A fresh domain for `prefix` whose names no other user holds: its token recorded and its node
/// counter created owner-only. Called under [`lock`].
pub(crate) fn start_fresh(run_dir: &Path, prefix: &str) -> Result<Config> {
    let mut last = None;
    for _ in 0..TOKEN_TRIES {
        let token = fresh_token()?;
        let iox_prefix = iceoryx2_prefix(prefix, &token);
        let config = config(run_dir, &iox_prefix)?;
        if let Some(taken) = foreign_files(&iox_prefix).into_iter().next() {
            last = Some(taken);
            continue;
        }
        write_token(run_dir, prefix, &token)?;
        return Ok(config);
    }
    let (path, owner) = last.unwrap_or_default();
    Err(SetupError::Foreign {
        path,
        owner,
        prefix: prefix.to_string(),
        tries: TOKEN_TRIES,
    }
    .into())
}
