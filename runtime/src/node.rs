//! One iceoryx2 node per process, isolated per rig prefix.

use anyhow::{Context, Result};
use hilrig_ipc_schema::Ipc;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

/// Environment variable that sets the iceoryx2 file prefix; tests give each run its own, so
/// parallel rigs cannot see each other. Children of `hilrig run` inherit it.
pub const PREFIX_ENV: &str = "HILRIG_IPC_PREFIX";

/// The prefix in force: `HILRIG_IPC_PREFIX`, or `hilrig_`.
pub fn prefix() -> String {
    std::env::var(PREFIX_ENV).unwrap_or_else(|_| "hilrig_".to_string())
}

/// The iceoryx2 config every hilrig process uses: defaults, our prefix, dead-node cleanup on.
/// Passed explicitly so no `config/iceoryx2.toml` in the working directory is ever read.
pub fn ipc_config() -> Result<Config> {
    let mut config = Config::default();
    let prefix = prefix();
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| {
        anyhow::anyhow!("{PREFIX_ENV}='{prefix}' is not a valid file-name prefix: {e:?}")
    })?;
    config.global.node.cleanup_dead_nodes_on_creation = true;
    config.global.node.cleanup_dead_nodes_on_destruction = true;
    config.global.service.cleanup_dead_nodes_on_open = true;
    Ok(config)
}

/// Creates this process's node, named `name` (e.g. `plant`, `dyno-front`), after removing the
/// resources of any dead node of the same prefix (a crashed earlier run).
pub fn create(name: &str) -> Result<Node<Ipc>> {
    set_log_level_from_env_or(LogLevel::Error);
    let config = ipc_config()?;
    let node_name =
        NodeName::new(name).map_err(|e| anyhow::anyhow!("bad node name '{name}': {e:?}"))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .with_context(|| format!("cannot create the iceoryx2 node '{name}'"))?;
    node.try_cleanup_dead_nodes();
    Ok(node)
}

/// True when no live iceoryx2 node of this prefix exists (every process of every rig in this
/// domain has exited; dead ones do not count).
pub fn domain_is_idle() -> Result<bool> {
    let config = ipc_config()?;
    let mut alive = false;
    Node::<Ipc>::list(&config, |state| {
        if let NodeState::Alive(_) = state {
            alive = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("cannot list iceoryx2 nodes: {e:?}"))?;
    Ok(!alive)
}

/// Removes the domain's last shared-memory file — iceoryx2's persistent node counter — once no
/// node of this prefix is alive, so a finished run leaves nothing behind in `/dev/shm`.
/// Called by `hilrig run` after every child has exited. Returns whether it removed anything.
pub fn remove_idle_domain() -> Result<bool> {
    if !domain_is_idle()? {
        return Ok(false);
    }
    let config = ipc_config()?;
    // Dead nodes' leftovers first (a crashed child), then the counter segment.
    if let Ok(node) = NodeBuilder::new()
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
    {
        node.try_cleanup_dead_nodes();
    }
    if !domain_is_idle()? {
        return Ok(false);
    }
    // SAFETY: no live node of this prefix exists (checked just above), which is the
    // function's requirement; a process starting right now would recreate the segment.
    let removed = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<Ipc>(&config) }
        .map_err(|e| anyhow::anyhow!("cannot remove the iceoryx2 management segment: {e:?}"))?;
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
    let config = ipc_config()?;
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
