//! One plant tick with the units the plant runs itself: `PlantCore::step` (driver, vehicle,
//! commands, and with `[energy]` the DC circuit and its power-flow controller) plus each
//! virtual unit's step (`VirtualUnits::answer`), against the same tick with the units' torques
//! coming from elsewhere (what a rig with a stand per axle costs the plant).
//!
//! Why: a virtual unit and the energy equipment run inside the plant's hard-timed tick, so
//! they must fit in its period with room to spare (1 ms at 1 kHz, 100 µs at 10 kHz). Run with
//! `cargo bench --bench plant_tick`.

use std::hint::black_box;

#[path = "../tests/integration/rig_text.rs"]
mod rig_text;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hilrig_config::Rig;
use hilrig_ipc_schema::{AxleFeedback, RigState};
use hilrig_plant_core::{PlantCore, TickContext, VirtualUnits};

/// The plant's tick of `rig`, its units' answers fed back one tick late as the loop does.
struct Tick {
    rig: Rig,
    core: PlantCore,
    virtuals: VirtualUnits,
    tick: u64,
}

impl Tick {
    fn new(rig: Rig) -> Tick {
        let core = PlantCore::new(&rig).expect("core");
        let virtuals = VirtualUnits::new(&rig, core.state()).expect("virtual units");
        Tick {
            rig,
            core,
            virtuals,
            tick: 0,
        }
    }

    /// One tick; a unit that is not virtual answers with a constant 500 N·m.
    fn step(&mut self) {
        for ui in 0..self.rig.units.len() {
            let mut answer = AxleFeedback {
                tick_echo: self.tick.wrapping_sub(1),
                shaft_torque_nm: 500.0,
                ..AxleFeedback::default()
            };
            if self.virtuals.is_virtual(ui) {
                self.virtuals.take(ui, &mut answer);
            }
            self.core.accept(ui, Some(&answer), true);
        }
        let out = self.core.step(&TickContext {
            tick: self.tick,
            rig_state: RigState::Running,
            stop: None,
            deadline_misses: 0,
            late_feedback: 0,
            plan: None,
            conditions: None,
        });
        for (ui, unit) in self.rig.units.iter().enumerate() {
            self.virtuals
                .answer(ui, ui as u32, &out.commands[unit.axle]);
        }
        black_box(out);
        self.tick += 1;
    }
}

/// `builtin:NAME` with every unit virtual (`[unit.dyno]` tables dropped) when `virtual_units`.
fn rig(name: &str, virtual_units: bool, energy: bool) -> Rig {
    let (_, text) = hilrig_config::BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == name)
        .expect("built-in rig");
    let mut text = text.to_string();
    if !energy {
        text = text.replace("[energy]\npreset = \"truck_6x6\"\n", "");
    }
    if virtual_units {
        text = rig_text::all_virtual(&text);
    }
    hilrig_config::parse(&text, name, None).expect("rig")
}

fn bench_tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("plant_tick");
    let cases = [
        ("truck-3-stands", rig("truck-6x6", false, false)),
        (
            "truck-2-stands-1-virtual+energy",
            rig("truck-6x6-energy", false, true),
        ),
        (
            "truck-3-virtual+energy",
            rig("truck-6x6-energy", true, true),
        ),
        (
            "car-2-virtual-induction",
            rig("awd-car-induction", true, false),
        ),
        (
            "mining-1-virtual+energy",
            rig("mining-dump-truck", false, true),
        ),
    ];
    for (name, rig) in cases {
        let mut tick = Tick::new(rig);
        // Past the launch, so the units carry torque.
        for _ in 0..3000 {
            tick.step();
        }
        group.bench_function(BenchmarkId::new("1kHz", name), |b| b.iter(|| tick.step()));
    }
    group.finish();
}

criterion_group!(benches, bench_tick);
criterion_main!(benches);
