//! The lines `hilrig test` prints while its plan runs: each step's end with how its checks came
//! out, and each run-time parameter change, as the plant records them on `/rig/events`. A
//! subscriber like any logger's: the plant never waits for it (the service overflows safely;
//! a line lost to a burst is still in the summary printed at the end).

use hilrig_config::Rig;
use hilrig_ipc_schema::{Ipc, RigEvent, RigServices, event_kind};
use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;

/// How many events the subscriber holds between two polls (a sweep ends steps quickly).
const BUFFER: usize = 256;

/// The plan's event subscriber.
pub(crate) struct PlanLog {
    events: Subscriber<Ipc, RigEvent, ()>,
    // Last, so the subscriber goes before the node that owns it.
    _node: Node<Ipc>,
}

impl PlanLog {
    /// Subscribes to `rig`'s events; `None` when that cannot be done (the run goes on).
    pub(crate) fn start(rig: &Rig) -> Option<PlanLog> {
        let node =
            hilrig_runtime::node::create(&format!("launcher-plan-{}", std::process::id())).ok()?;
        let events = RigServices::new(&node, &rig.name)
            .events()
            .ok()?
            .subscriber_builder()
            .buffer_size(BUFFER)
            .create()
            .ok()?;
        Some(PlanLog {
            events,
            _node: node,
        })
    }

    /// The lines for the step ends and parameter changes received since the last call.
    pub(crate) fn lines(&mut self) -> Vec<String> {
        let mut out = Vec::new();
        while let Ok(Some(sample)) = self.events.receive() {
            let e = *sample;
            let what = match e.kind {
                event_kind::PLAN_STEP => "",
                event_kind::PARAMETER_SET => "set ",
                _ => continue,
            };
            out.push(format!("  {what}{} (t = {:.3} s)", e.reason, e.time_s));
        }
        out
    }
}
