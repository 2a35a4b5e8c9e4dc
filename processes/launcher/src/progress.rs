//! The line `hilrig run` keeps up to date on a terminal while its rig runs.
//!
//! Lockstep runs get a progress bar over simulated time (with the real-time factor and an
//! estimate of the time left); realtime runs a status line with simulated time, speed and the
//! missed periods so far. Both read the plant's state like any logger does: a subscriber of
//! `plant/state` with a one-sample buffer, so the launcher only ever sees the newest state and the
//! plant never waits for it (the service overflows safely).
//!
//! Only on a terminal: when stderr is a file or a pipe (CI, scripts, tests), nothing is drawn and
//! no IPC port is opened, so logs stay plain text.

use hilrig_config::{Mode, Rig};
use hilrig_ipc_schema::{Ipc, PlantState, RigServices};
use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Redraws at most this often (the launcher polls every few ms).
const REDRAW: Duration = Duration::from_millis(100);

/// The live line; dropped (or [`Progress::finish`]ed) when the run ends.
pub(crate) struct Progress {
    bar: ProgressBar,
    state: Subscriber<Ipc, PlantState, ()>,
    lockstep: bool,
    total_s: f64,
    started: Instant,
    last_draw: Option<Instant>,
    // Last, so the subscriber goes before the node that owns it.
    _node: Node<Ipc>,
}

impl Progress {
    /// A bar (lockstep) or status line (realtime) for `rig`, or `None` when stderr is not a
    /// terminal or the plant's state cannot be subscribed to (the run goes on without it).
    pub(crate) fn start(rig: &Rig, mode: Mode) -> Option<Progress> {
        if !std::io::stderr().is_terminal() {
            return None;
        }
        let node =
            hilrig_runtime::node::create(&format!("launcher-{}", std::process::id())).ok()?;
        let state = RigServices::new(&node, &rig.name)
            .plant_state()
            .ok()?
            .subscriber_builder()
            .buffer_size(1)
            .create()
            .ok()?;
        let lockstep = mode == Mode::Lockstep;
        let total_s = rig.run.duration_s;
        let bar = if lockstep {
            // Simulated milliseconds, so the bar moves smoothly on short runs too.
            let bar = ProgressBar::with_draw_target(
                Some((total_s * 1000.0).round().max(1.0) as u64),
                ProgressDrawTarget::stderr(),
            );
            bar.set_style(
                ProgressStyle::with_template("  {bar:32.cyan/blue} {percent:>3}% {msg} ETA {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            bar
        } else {
            let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template("  {spinner} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            bar
        };
        bar.set_message("waiting for the plant and its units");
        Some(Progress {
            bar,
            state,
            lockstep,
            total_s,
            started: Instant::now(),
            last_draw: None,
            _node: node,
        })
    }

    /// Takes the newest plant state, if any, and redraws (rate-limited).
    pub(crate) fn update(&mut self) {
        let mut newest = None;
        while let Ok(Some(sample)) = self.state.receive() {
            newest = Some(*sample);
        }
        let Some(s) = newest else {
            return;
        };
        if self.last_draw.is_some_and(|at| at.elapsed() < REDRAW) {
            return;
        }
        self.last_draw = Some(Instant::now());
        let speed_kmh = s.speed_mps * 3.6;
        if self.lockstep {
            let wall_s = self.started.elapsed().as_secs_f64().max(1e-3);
            self.bar
                .set_position((s.time_s * 1000.0).round().max(0.0) as u64);
            self.bar.set_message(format!(
                "{:.1}/{:.1} s simulated · {speed_kmh:.1} km/h · {:.0}× real time",
                s.time_s,
                self.total_s,
                s.time_s / wall_s
            ));
        } else {
            self.bar.tick();
            self.bar.set_message(format!(
                "{:.1} s · {speed_kmh:.1} km/h (cycle {:.1}) · {} missed periods · {} late answers",
                s.time_s,
                s.target_speed_mps * 3.6,
                s.deadline_misses,
                s.late_feedback
            ));
        }
    }

    /// Prints `line` above the live line.
    pub(crate) fn println(&self, line: &str) {
        self.bar.println(line);
    }

    /// Clears the line, leaving the terminal to the run's summary.
    pub(crate) fn finish(self) {
        self.bar.finish_and_clear();
    }
}
