//! The unit's report (`dyno-<id>.json`, [`DynoReport`]): ticks answered, the allocation
//! evidence of the hard-timed path, and what the backend knows (energy books, CAN counters).

use crate::backend::{self, StandBackend};
use hilrig_results::DynoReport;
use hilrig_runtime::alloc;

/// Attaching what the backend knows to a unit's report.
pub(crate) trait WithBackend {
    /// The same report with the dyno's energy books and, for CAN, its counters.
    fn with_backend(self, backend: &StandBackend) -> Self;
}

impl WithBackend for DynoReport {
    fn with_backend(self, backend: &StandBackend) -> Self {
        let m = backend.measurement();
        let (drawn_j, returned_j) = backend.pu_electrical_energy_j();
        Self {
            can: backend.report(),
            dyno_energy_absorbed_kwh: DynoReport::kwh(m.dyno_energy_absorbed_j),
            dyno_energy_motoring_kwh: DynoReport::kwh(m.dyno_energy_motoring_j),
            pu_electrical_drawn_kwh: DynoReport::kwh(drawn_j),
            pu_electrical_returned_kwh: DynoReport::kwh(returned_j),
            ..self
        }
    }
}

/// Ticks answered and the allocation evidence.
#[derive(Default)]
pub(crate) struct Counters {
    unit: String,
    realtime: String,
    ticks: u64,
    allocations_after_first: Option<u64>,
    allocations_after_last: u64,
    /// Allocations inside iceoryx2's send and notify after the first answer.
    ipc_allocations: u64,
}

impl Counters {
    /// Nothing answered yet by unit `unit`, running with the real-time `realtime` grant.
    pub(crate) fn new(unit: &str, realtime: String) -> Self {
        Counters {
            unit: unit.to_string(),
            realtime,
            ..Counters::default()
        }
    }

    /// After each answer: the hard-timed path is everything between the first and the last.
    pub(crate) fn answered(&mut self, ipc_allocations: u64) {
        self.ticks += 1;
        let now = alloc::allocations();
        if self.allocations_after_first.is_some() {
            self.ipc_allocations += ipc_allocations;
        }
        self.allocations_after_first.get_or_insert(now);
        self.allocations_after_last = now;
    }

    pub(crate) fn outcome(&self, exit_code: i32, message: String) -> DynoReport {
        DynoReport {
            unit: self.unit.clone(),
            exit_code,
            message,
            ticks: self.ticks,
            hot_path_allocations: self.allocations_after_last.saturating_sub(
                self.allocations_after_first
                    .unwrap_or(self.allocations_after_last),
            ),
            ipc_loans: 0,
            ipc_allocations: self.ipc_allocations,
            realtime: self.realtime.clone(),
            can: None,
            dyno_energy_absorbed_kwh: Some(0.0),
            dyno_energy_motoring_kwh: Some(0.0),
            pu_electrical_drawn_kwh: Some(0.0),
            pu_electrical_returned_kwh: Some(0.0),
        }
    }

    /// The outcome of a unit refused before it started anything.
    pub(crate) fn refused(unit: &hilrig_config::Unit, refusal: backend::Refusal) -> DynoReport {
        Counters {
            unit: unit.id.clone(),
            ..Counters::default()
        }
        .outcome(refusal.exit_code, refusal.message)
    }
}
