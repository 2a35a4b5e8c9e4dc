//! One iceoryx2 node per process, isolated per rig prefix and per user.
//!
//! Every hilrig process creates its node here, so this is where a rig's shared memory is made
//! its user's alone: iceoryx2's root path (node and service records, event sockets) is in the
//! user's run directory ([`crate::rundir`], 0700), and the names in `/dev/shm` carry a random
//! token per prefix that a rig's first process draws ([`crate::domain`]), so another user can
//! neither predict nor take them. iceoryx2 itself creates every file in `/dev/shm` mode 0600
//! except its node counter, which [`crate::domain`] creates first, 0600 too.

use crate::domain;
use crate::rundir::{self, SetupError};
use anyhow::{Context, Result};
use hilrig_ipc_schema::Ipc;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use std::path::Path;

/// Environment variable that sets the prefix of a rig's shared-memory files; tests give each
/// run its own, so parallel rigs cannot see each other. Children of `hilrig run` inherit it.
pub const PREFIX_ENV: &str = "HILRIG_IPC_PREFIX";

/// The longest `HILRIG_IPC_PREFIX`, bytes (with the domain token and iceoryx2's hashes, a
/// file name stays well inside the 255 bytes a name may have).
pub const PREFIX_MAX_LEN: usize = 32;

/// The prefix in force: `HILRIG_IPC_PREFIX`, or `hilrig_` (not yet checked: [`checked_prefix`]).
pub fn prefix() -> String {
    std::env::var(PREFIX_ENV).unwrap_or_else(|_| "hilrig_".to_string())
}

/// The prefix in force, if it is 1 to [`PREFIX_MAX_LEN`] ASCII letters, digits, `-` or `_`.
pub fn checked_prefix() -> Result<String, SetupError> {
    let prefix = prefix();
    let ok = !prefix.is_empty()
        && prefix.len() <= PREFIX_MAX_LEN
        && prefix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if ok {
        Ok(prefix)
    } else {
        Err(SetupError::Prefix {
            value: prefix.chars().take(80).collect(),
        })
    }
}

/// What every process that uses shared memory needs before it starts: a valid prefix and a run
/// directory that is this user's alone. `hilrig` checks it first and exits 2 without it.
pub fn check_setup() -> Result<(), SetupError> {
    checked_prefix()?;
    rundir::ensure()?;
    Ok(())
}

/// The iceoryx2 config of the prefix's current domain, or `None` when no process of it has
/// started since its last one left (for looking at a domain; [`create`] starts one).
pub fn current_config() -> Result<Option<Config>> {
    let prefix = checked_prefix()?;
    let dir = rundir::ensure()?;
    match domain::read_token(&dir, &prefix)? {
        Some(token) => Ok(Some(domain::config(
            &dir,
            &domain::iceoryx2_prefix(&prefix, &token),
        )?)),
        None => Ok(None),
    }
}

/// Creates this process's node, named `name` (e.g. `plant`, `dyno-front`), in the prefix's
/// live domain or, when no process of it lives, in a fresh one; then removes the resources of
/// any dead node of the domain (a crashed earlier process).
pub fn create(name: &str) -> Result<Node<Ipc>> {
    set_log_level_from_env_or(LogLevel::Error);
    let prefix = checked_prefix()?;
    let dir = rundir::ensure()?;
    let node_name =
        NodeName::new(name).map_err(|e| anyhow::anyhow!("bad node name '{name}': {e:?}"))?;
    let _lock = domain::lock(&dir)?;
    let config = join_or_start(&dir, &prefix)?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .with_context(|| format!("cannot create the iceoryx2 node '{name}'"))?;
    domain::check_node_counter(&config)?;
    node.try_cleanup_dead_nodes();
    Ok(node)
}

/// Under the domains lock: the live domain of `prefix`, or a fresh one (a dead one retired).
fn join_or_start(dir: &Path, prefix: &str) -> Result<Config> {
    if let Some(token) = domain::read_token(dir, prefix)? {
        let config = domain::config(dir, &domain::iceoryx2_prefix(prefix, &token))?;
        if has_live_node(&config)? {
            return Ok(config);
        }
        let _ = retire(&config);
    }
    domain::start_fresh(dir, prefix)
}

/// True when the domain of `config` has a live node.
fn has_live_node(config: &Config) -> Result<bool> {
    let mut alive = false;
    Node::<Ipc>::list(config, |state| {
        if let NodeState::Alive(_) = state {
            alive = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("cannot list iceoryx2 nodes: {e:?}"))?;
    Ok(alive)
}

/// True when no live iceoryx2 node of this prefix exists (every process of every rig in this
/// domain has exited; dead ones do not count).
pub fn domain_is_idle() -> Result<bool> {
    match current_config()? {
        Some(config) => Ok(!has_live_node(&config)?),
        None => Ok(true),
    }
}

/// Removes what the domain of `config`, which has no live node, left: dead nodes' resources,
/// then its node counter. Returns whether the counter was there to remove.
fn retire(config: &Config) -> Result<bool> {
    if let Ok(node) = NodeBuilder::new()
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
    {
        node.try_cleanup_dead_nodes();
    }
    if has_live_node(config)? {
        return Ok(false);
    }
    // SAFETY: no live node of this domain exists (checked just above, under the domains lock,
    // which every node creation takes), which is the function's requirement.
    let removed = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<Ipc>(config) }
        .map_err(|e| anyhow::anyhow!("cannot remove the iceoryx2 management segment: {e:?}"))?;
    Ok(removed)
}

/// Removes the domain's last shared-memory file — iceoryx2's persistent node counter — and
/// forgets its token once no node of this prefix is alive, so a finished run leaves nothing
/// behind in `/dev/shm` and the next one gets fresh names. Called by `hilrig run` after every
/// child has exited, and by every other hilrig process as it exits. Returns whether it removed
/// anything.
pub fn remove_idle_domain() -> Result<bool> {
    let prefix = checked_prefix()?;
    let dir = rundir::ensure()?;
    let _lock = domain::lock(&dir)?;
    let Some(token) = domain::read_token(&dir, &prefix)? else {
        return Ok(false);
    };
    let config = domain::config(&dir, &domain::iceoryx2_prefix(&prefix, &token))?;
    if has_live_node(&config)? {
        return Ok(false);
    }
    let removed = retire(&config)?;
    domain::remove_token(&dir, &prefix);
    Ok(removed)
}

/// How long [`create_reclaiming`] keeps trying while dead nodes' resources are being removed.
const RECLAIM_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(3);

/// Creates a single-writer service with `create`; if it exists, it may be a leftover of a
/// process that was SIGKILLed (or is being cleaned up by a process starting at the same time):
/// clean up dead nodes and retry for a few seconds. Only a service that still exists after that
/// has a live writer, and the caller's [`OpenErrorKind::Exists`] error is returned.
pub fn create_reclaiming<T>(
    node: &Node<Ipc>,
    mut create: impl FnMut() -> Result<T, hilrig_ipc_schema::OpenError>,
) -> Result<T, hilrig_ipc_schema::OpenError> {
    let start = std::time::Instant::now();
    loop {
        match create() {
            Err(e)
                if e.kind == hilrig_ipc_schema::OpenErrorKind::Exists
                    && start.elapsed() < RECLAIM_TIMEOUT =>
            {
                node.try_cleanup_dead_nodes();
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            other => return other,
        }
    }
}

/// Removes what dead nodes of this prefix left behind (a launcher calls it once before it starts
/// the rig, so its children do not race each other cleaning up).
pub fn cleanup_dead_nodes() -> Result<()> {
    let node = create("cleanup")?;
    node.try_cleanup_dead_nodes();
    Ok(())
}

/// Whether the process `pid` still has a live iceoryx2 node named `name` in this prefix (a
/// killed process's node reads dead at once, even before its parent reaps it).
pub fn is_alive(name: &str, pid: u32) -> Result<bool> {
    find_alive(name, Some(pid))
}

/// Whether any process has a live iceoryx2 node named `name` in this prefix.
pub fn is_any_alive(name: &str) -> Result<bool> {
    find_alive(name, None)
}

/// A live node named `name` (of process `pid`, if given) in this prefix.
fn find_alive(name: &str, pid: Option<u32>) -> Result<bool> {
    let Some(config) = current_config()? else {
        return Ok(false);
    };
    let mut alive = false;
    Node::<Ipc>::list(&config, |state| {
        if let NodeState::Alive(view) = &state
            && let Some(details) = view.details()
            && details.name().as_str() == name
            && pid.is_none_or(|p| u32::try_from(details.process_id().value()).ok() == Some(p))
        {
            alive = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("cannot list iceoryx2 nodes: {e:?}"))?;
    Ok(alive)
}
