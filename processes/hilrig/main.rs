//! `hilrig`: one command that starts any role of a hardware-in-the-loop rig.
//!
//! `hilrig run` starts a whole rig on this machine; `hilrig plant`, `hilrig dyno --unit ID` and
//! `hilrig log` start one process each, as an operator does on a real rig where each stand's
//! process runs beside its machines. Every role loads the same config file.
//! `hilrig export` and `hilrig report` turn a recording into CSV files and an HTML page
//! (the `hilrig-report` crate).
//!
//! Exit codes: 0 completed, 1 fault, 2 bad usage or config (nothing started), 3 stopped by a
//! signal, 4 internal error.

use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};
use hilrig_config::{Mode, Rig};
use hilrig_runtime::exit;

/// Every allocation is counted: the plant and the dyno report how many happened on their
/// hard-timed paths (the tests require none).
#[global_allocator]
static ALLOCATOR: hilrig_runtime::alloc::Counting = hilrig_runtime::alloc::Counting;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "hilrig",
    version,
    about = "Hardware-in-the-loop runtime for multi-axle powertrain test rigs",
    long_about = "Hardware-in-the-loop runtime for multi-axle powertrain test rigs.\n\n\
        Without a subcommand, runs the built-in default rig (`hilrig run`).\n\n\
        Exit codes: 0 completed, 1 fault, 2 bad usage or config, 3 stopped by a signal, 4 internal error."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Cmd>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    Lockstep,
    Realtime,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::Lockstep => Mode::Lockstep,
            ModeArg::Realtime => Mode::Realtime,
        }
    }
}

/// Real-time requests shared by the hard-timed roles.
#[derive(clap::Args, Clone, Debug, Default)]
struct RealtimeArgs {
    /// Pin the loop thread to this CPU.
    #[arg(long)]
    cpu: Option<usize>,
    /// Run the loop thread under SCHED_FIFO at this priority (1-99).
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    fifo: Option<i32>,
    /// Lock all memory (mlockall) so the loop never page-faults.
    #[arg(long)]
    mlock: bool,
}

impl RealtimeArgs {
    /// The config's requests, each overridden by the flag when given.
    fn request(
        &self,
        config: &hilrig_config::Realtime,
    ) -> hilrig_runtime::realtime::RealtimeRequest {
        hilrig_runtime::realtime::RealtimeRequest {
            cpu: self.cpu.or(config.cpu),
            fifo_priority: self.fifo.or(config.fifo_priority),
            lock_memory: self.mlock || config.lock_memory,
        }
    }
}

fn policy_from_config(p: hilrig_config::OverrunPolicy) -> hilrig_plant::OverrunPolicy {
    match p {
        hilrig_config::OverrunPolicy::Count => hilrig_plant::OverrunPolicy::CountOnly,
        hilrig_config::OverrunPolicy::FaultAfterConsecutive(n) => {
            hilrig_plant::OverrunPolicy::FaultAfterConsecutive(n)
        }
        hilrig_config::OverrunPolicy::FaultAfterBudget(n) => {
            hilrig_plant::OverrunPolicy::FaultAfterBudget(n)
        }
    }
}

/// The live view (Foxglove WebSocket) of a logger.
#[derive(clap::Args, Clone, Debug)]
struct LiveArgs {
    /// Also serve a live view over the Foxglove WebSocket protocol while recording (in the
    /// Foxglove app: Open connection → Foxglove WebSocket → the printed ws:// URL).
    #[arg(long)]
    live: bool,
    /// Address the live view listens on, IP:PORT (port 0: any free port). Loopback by default;
    /// another address lets other machines watch.
    #[arg(long, default_value = hilrig_logger::DEFAULT_LIVE_ADDR, requires = "live")]
    live_addr: std::net::SocketAddr,
    /// Highest rate per topic the live view sends, Hz of wall time (0: every sample; the rig
    /// status is never thinned).
    #[arg(long, default_value_t = hilrig_logger::DEFAULT_LIVE_RATE_HZ, value_parser = parse_rate,
        requires = "live")]
    live_rate_hz: f64,
}

impl Default for LiveArgs {
    fn default() -> Self {
        let d = hilrig_logger::LiveOptions::default();
        LiveArgs {
            live: false,
            live_addr: d.addr,
            live_rate_hz: d.rate_hz,
        }
    }
}

impl LiveArgs {
    fn options(&self) -> Option<hilrig_logger::LiveOptions> {
        self.live.then_some(hilrig_logger::LiveOptions {
            addr: self.live_addr,
            rate_hz: self.live_rate_hz,
        })
    }
}

/// A rate in Hz, 0 or more.
fn parse_rate(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(r) if r.is_finite() && r >= 0.0 => Ok(r),
        _ => Err(format!(
            "'{text}' is not a rate in Hz (0 or more; 0 sends every sample)"
        )),
    }
}

/// What `hilrig identify`'s duplicate tracks.
#[derive(Clone, Copy, ValueEnum)]
enum TrackingArg {
    /// Shaft speeds when the record has every driven axle's, else vehicle speed.
    Auto,
    /// Vehicle speed only, with an assumed torque split (`--split`).
    Speed,
    /// Every driven axle's shaft speed.
    ShaftSpeeds,
}

/// Which shaft speeds `hilrig identify` takes from a hilrig recording.
#[derive(Clone, Copy, ValueEnum)]
enum ShaftSpeedArg {
    /// What the stands measured (the units' answers).
    Measured,
    /// What the plant commanded (its virtual wheels' shaft speeds).
    Commanded,
}

#[derive(Clone, Copy, ValueEnum)]
enum WakeArg {
    /// Block on the tick event.
    Event,
    /// Spin on the command subscriber (isolated cores only).
    BusyPoll,
}

/// `UNIT:KIND@TICK[+COUNT]` for `hilrig run --inject`.
fn parse_run_inject(text: &str) -> Result<(String, String), String> {
    let (unit, spec) = text
        .split_once(':')
        .ok_or_else(|| format!("'{text}': use UNIT:KIND@TICK[+COUNT]"))?;
    hilrig_dyno::Inject::parse(spec)?;
    Ok((unit.to_string(), spec.to_string()))
}

/// `count`, `consecutive:N` or `budget:N`.
fn parse_policy(text: &str) -> Result<hilrig_plant::OverrunPolicy, String> {
    use hilrig_plant::OverrunPolicy as P;
    let number = |n: &str| {
        n.parse::<u64>()
            .map_err(|e| format!("'{n}' is not a count: {e}"))
    };
    match text.split_once(':') {
        None if text == "count" => Ok(P::CountOnly),
        Some(("consecutive", n)) => Ok(P::FaultAfterConsecutive(number(n)?.max(1))),
        Some(("budget", n)) => Ok(P::FaultAfterBudget(number(n)?)),
        _ => Err(format!("'{text}': use count, consecutive:N or budget:N")),
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a whole rig here: plant, one dyno process per unit, and a logger.
    Run {
        /// Rig config (TOML path or builtin:NAME); default: the built-in 2-axle AWD car.
        config: Option<String>,
        /// Output folder for run.mcap, summary.json and the processes' logs.
        #[arg(long, default_value = "runs/latest")]
        out: PathBuf,
        /// Override the config's [rig] mode.
        #[arg(long, value_enum)]
        mode: Option<ModeArg>,
        /// Do not start a logger.
        #[arg(long, conflicts_with = "live")]
        no_log: bool,
        #[command(flatten)]
        live: LiveArgs,
        /// Fault injection (the fault-injection suite): UNIT:KIND@TICK[+COUNT], passed to that
        /// unit's dyno as --inject. Never on a real rig.
        #[arg(long, value_parser = parse_run_inject, hide = true)]
        inject: Vec<(String, String)>,
    },
    /// Run the plant (the virtual vehicle) of a rig.
    Plant {
        /// Rig config (TOML path or builtin:NAME).
        config: String,
        /// Override the config's [rig] mode.
        #[arg(long, value_enum)]
        mode: Option<ModeArg>,
        /// Wait for a logger, and in lockstep never outrun it.
        #[arg(long)]
        wait_logger: bool,
        /// Write the plant's report (JSON) here.
        #[arg(long)]
        result: Option<PathBuf>,
        /// Seconds to wait for every unit's hello.
        #[arg(long, default_value_t = 30.0)]
        hello_timeout: f64,
        /// Hold the rig armed once every unit has said hello, until `hilrig start --rig NAME`;
        /// a unit that dies meanwhile may be restarted and rejoins.
        #[arg(long)]
        hold: bool,
        /// When missed periods fault the rig: count, consecutive:N or budget:N (default: the
        /// config's [timing] overrun_policy).
        #[arg(long, value_parser = parse_policy)]
        overrun_policy: Option<hilrig_plant::OverrunPolicy>,
        /// Busy-wait this many µs before each deadline instead of sleeping to it (default: the
        /// config's [timing] spin_us).
        #[arg(long)]
        spin_us: Option<u64>,
        #[command(flatten)]
        realtime: RealtimeArgs,
    },
    /// Run the dyno process of one unit (one stand).
    Dyno {
        /// Rig config (TOML path or builtin:NAME).
        config: String,
        /// Unit id, as in the config's [[unit]] id.
        #[arg(long)]
        unit: String,
        /// Seconds to wait for the plant's first command.
        #[arg(long, default_value_t = 60.0)]
        start_timeout: f64,
        /// How to wait for the plant's commands (default: the unit's `wake` in the config).
        #[arg(long, value_enum)]
        wake: Option<WakeArg>,
        /// Write the unit's report (JSON) here.
        #[arg(long)]
        result: Option<PathBuf>,
        #[command(flatten)]
        realtime: RealtimeArgs,
        /// Fault injection, for proving the plant's supervision: break this unit's answers
        /// from command tick TICK on, COUNT of them (KIND@TICK[+COUNT]; KIND: nan-torque,
        /// inf-torque, neg-inf-speed, over-torque, past-echo, schema). Never on a real rig.
        #[arg(long, value_parser = hilrig_dyno::Inject::parse, hide = true)]
        inject: Option<hilrig_dyno::Inject>,
    },
    /// Carry a rig's unit services between this host and the others over Zenoh (one bridge
    /// per host, for units on other computers than the plant's: `[[unit]] host`).
    ///
    /// On the plant's host it stands in for the remote units; on a unit's host it stands in
    /// for the plant. Exit codes: 0 the rig ended and everything was relayed, 1 a link or a
    /// unit was lost (or the other host runs another hilrig schema), 2 bad config or host,
    /// 3 stopped by a signal, 4 internal error.
    Bridge {
        /// Rig config (TOML path or builtin:NAME); every host loads the same file.
        config: String,
        /// This host, as the config's [[host]] name.
        #[arg(long)]
        host: String,
        /// Seconds to wait for anything to relay.
        #[arg(long, default_value_t = 60.0)]
        start_timeout: f64,
        /// Write the bridge's outcome (JSON) here.
        #[arg(long)]
        result: Option<PathBuf>,
    },
    /// Attach to a running rig and record it to MCAP.
    Log {
        /// Rig name ([rig] name in its config).
        #[arg(long)]
        rig: String,
        /// Output MCAP file.
        #[arg(long, default_value = "hilrig.mcap")]
        out: PathBuf,
        /// Rig config to store in the recording's metadata (optional).
        #[arg(long)]
        config: Option<String>,
        /// Seconds to wait for the rig's plant to appear.
        #[arg(long, default_value_t = 60.0)]
        attach_timeout: f64,
        /// Samples per topic the logger may fall behind before it loses the oldest (at most
        /// the rig's subscriber buffer, 2048).
        #[arg(long, default_value_t = hilrig_ipc_schema::SUBSCRIBER_BUFFER as u64,
              value_parser = clap::value_parser!(u64).range(1..=hilrig_ipc_schema::SUBSCRIBER_BUFFER as u64))]
        buffer_samples: u64,
        /// Write what was recorded and lost per topic (JSON) here.
        #[arg(long)]
        result: Option<PathBuf>,
        #[command(flatten)]
        live: LiveArgs,
    },
    /// Stop a running rig: a controlled stop (units to zero torque, the vehicle braked to
    /// standstill, then stopped), or with --estop an immediate torque-off.
    ///
    /// Exit codes: 0 the plant took the request, 1 it refused it (the rig had already ended),
    /// 2 no plant runs that rig, 4 the plant did not answer.
    Stop {
        /// Rig name ([rig] name in its config).
        #[arg(long)]
        rig: String,
        /// Immediate torque-off instead of a controlled stop: every unit brings its stand to its
        /// safe state at once.
        #[arg(long)]
        estop: bool,
        /// Seconds to wait for the plant's answer.
        #[arg(long, default_value_t = 2.0)]
        timeout: f64,
    },
    /// Start a rig whose plant holds it armed (`hilrig plant --hold`): every unit has said
    /// hello; the plant starts ticking.
    ///
    /// Exit codes: 0 the plant took the request, 1 it refused it (not armed), 2 no plant runs
    /// that rig, 4 the plant did not answer.
    Start {
        /// Rig name ([rig] name in its config).
        #[arg(long)]
        rig: String,
        /// Seconds to wait for the plant's answer.
        #[arg(long, default_value_t = 2.0)]
        timeout: f64,
    },
    /// Check a rig config and print what it describes; starts nothing.
    Check {
        /// Rig config (TOML path or builtin:NAME).
        config: String,
    },
    /// Export a recording as CSV: one file per topic, headers with units (`speed [m/s]`).
    Export {
        /// The recording (run.mcap); a truncated one is read up to its last complete chunk.
        recording: PathBuf,
        /// Output folder (default: `csv/` beside the recording).
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Identify what a recorded test did not measure: a virtual duplicate of the vehicle
    /// tracks the record (vehicle speed, or each axle's shaft speed) through controllers and
    /// reconstructs each axle's shaft torque, power, slip and normal load; the inverse-dynamics
    /// torque is computed beside it. Writes identified.csv and identify.json.
    ///
    /// Exit codes: 0 done, 1 the duplicate could not follow the record, 2 bad input, 4 cannot
    /// write the output.
    Identify {
        /// Rig config of the tested vehicle (TOML path or builtin:NAME).
        config: String,
        /// The record: a hilrig recording (.mcap) or a CSV with a time column and a speed
        /// column with units in the header (`time [s]`, `speed [km/h]`, `mph`, `speed_mps`),
        /// optionally `shaft_speed_<axle> [rad/s]` or `[rpm]` columns.
        #[arg(long)]
        record: PathBuf,
        /// Output folder (default: beside the record).
        #[arg(long)]
        out: Option<PathBuf>,
        /// What the duplicate tracks.
        #[arg(long, value_enum, default_value = "auto")]
        tracking: TrackingArg,
        /// From a hilrig recording: the shaft speeds the stands measured, or the ones the plant
        /// commanded.
        #[arg(long, value_enum, default_value = "measured")]
        shaft_speeds: ShaftSpeedArg,
        /// Torque split for speed-only tracking: one share per axle in config order, e.g.
        /// `0.46,0.54` (default: by each axle's unit peak torque).
        #[arg(long, value_delimiter = ',')]
        split: Option<Vec<f64>>,
    },
    /// Re-run a recording through the plant, without any dyno process, and check that every
    /// command and state it computes equals the recorded one, bit for bit.
    ///
    /// Exit codes: 0 identical, 1 a difference (the first one is printed: tick, topic, field),
    /// 2 bad input (not a hilrig recording, lost samples, no config).
    Replay {
        /// The recording (run.mcap).
        recording: PathBuf,
        /// The rig config, instead of the text the recording holds (must have the same hash).
        #[arg(long)]
        config: Option<String>,
    },
    /// Write a self-contained HTML report of a recording: metrics table and SVG plots.
    Report {
        /// The recording (run.mcap); a truncated one is read up to its last complete chunk.
        recording: PathBuf,
        /// Output folder for report.html (default: the recording's folder).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn load(spec: &str) -> Result<Rig, i32> {
    hilrig_config::load(spec).map_err(|errors| {
        eprintln!("hilrig: the rig config has errors:");
        for e in &errors.0 {
            eprintln!("  {e}");
        }
        exit::CONFIG
    })
}

fn main() {
    let cli = Cli::parse();
    let command = cli.command.unwrap_or(Cmd::Run {
        config: None,
        out: PathBuf::from("runs/latest"),
        mode: None,
        no_log: false,
        live: LiveArgs::default(),
        inject: Vec::new(),
    });
    // `run` cleans up after its children itself; `check` never touches shared memory.
    let single_ipc_process = matches!(
        command,
        Cmd::Plant { .. }
            | Cmd::Dyno { .. }
            | Cmd::Bridge { .. }
            | Cmd::Log { .. }
            | Cmd::Stop { .. }
            | Cmd::Start { .. }
    );
    let code = match run(command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hilrig: {e:#}");
            exit::INTERNAL
        }
    };
    // The last process of a prefix to leave removes iceoryx2's per-prefix node counter, so
    // processes started by hand leave no shared memory behind either.
    if single_ipc_process && let Err(e) = hilrig_runtime::node::remove_idle_domain() {
        eprintln!("hilrig: {e:#}");
    }
    std::process::exit(code);
}

fn run(command: Cmd) -> Result<i32> {
    match command {
        Cmd::Run {
            config,
            out,
            mode,
            no_log,
            live,
            inject,
        } => {
            let spec = config.unwrap_or_else(|| hilrig_config::DEFAULT_RIG.to_string());
            let rig = match load(&spec) {
                Ok(r) => r,
                Err(code) => return Ok(code),
            };
            if let Some((unit, _)) = inject.iter().find(|(u, _)| rig.unit(u).is_none()) {
                eprintln!("hilrig: --inject names unit '{unit}', which the rig does not have");
                return Ok(exit::CONFIG);
            }
            // A live view's address is checked before any process starts (the logger binds it).
            let live = live.options();
            if let Some(l) = &live
                && let Err(e) = hilrig_logger::check_live_addr(l.addr)
            {
                eprintln!("hilrig: {e}");
                return Ok(exit::CONFIG);
            }
            let options = hilrig_launcher::RunOptions {
                config: spec,
                out,
                mode: mode.map(Mode::from),
                log: !no_log,
                live: live.map(|l| hilrig_launcher::LiveView {
                    addr: l.addr,
                    rate_hz: l.rate_hz,
                }),
                exe: std::env::current_exe()?,
                inject,
            };
            eprintln!(
                "hilrig: running rig '{}' ({} axles, {} units, {}) → {}",
                rig.name,
                rig.axles.len(),
                rig.units.len(),
                options.mode.unwrap_or(rig.mode).name(),
                options.out.display()
            );
            let (summary, code) = hilrig_launcher::run(&rig, &options)?;
            print!("{}", summary.human());
            println!("  summary: {}", options.out.join("summary.json").display());
            Ok(code)
        }
        Cmd::Plant {
            config,
            mode,
            wait_logger,
            result,
            hello_timeout,
            hold,
            overrun_policy,
            spin_us,
            realtime,
        } => {
            let rig = match load(&config) {
                Ok(r) => r,
                Err(code) => return Ok(code),
            };
            let options = hilrig_plant::PlantOptions {
                mode: mode.map(Mode::from),
                wait_logger,
                hello_timeout_s: hello_timeout,
                hold,
                timing: hilrig_plant::TimingOptions {
                    policy: overrun_policy
                        .unwrap_or_else(|| policy_from_config(rig.timing.overrun_policy)),
                    spin_ns: spin_us.unwrap_or(rig.timing.spin_us) * 1000,
                },
                realtime: realtime.request(&rig.timing.plant),
            };
            let mut report = hilrig_plant::run(&rig, &options)?;
            report.finish();
            if let Some(path) = result {
                std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")?;
            }
            eprintln!(
                "plant[{}]: {} after {} ticks ({:.2} s simulated, {:.2} s wall): {}",
                rig.name,
                report.outcome,
                report.ticks,
                report.sim_time_s,
                report.wall_time_s,
                report.end_reason
            );
            Ok(match report.outcome.as_str() {
                "completed" => exit::OK,
                "aborted" => exit::ABORTED,
                _ => exit::FAULT,
            })
        }
        Cmd::Dyno {
            config,
            unit,
            start_timeout,
            wake,
            result,
            realtime,
            inject,
        } => {
            hilrig_runtime::shutdown::terminate_with_parent();
            let rig = match load(&config) {
                Ok(r) => r,
                Err(code) => return Ok(code),
            };
            let Some((_, unit_config)) = rig.unit(&unit) else {
                let ids: Vec<&str> = rig.units.iter().map(|u| u.id.as_str()).collect();
                eprintln!(
                    "hilrig: {}: no unit '{unit}' (units: {})",
                    rig.source.label,
                    if ids.is_empty() {
                        "none".to_string()
                    } else {
                        ids.join(", ")
                    }
                );
                return Ok(exit::CONFIG);
            };
            let outcome = hilrig_dyno::run(
                &rig,
                &hilrig_dyno::DynoOptions {
                    unit: unit.clone(),
                    start_timeout_s: start_timeout,
                    wake: match wake {
                        Some(WakeArg::Event) => hilrig_dyno::Wake::Event,
                        Some(WakeArg::BusyPoll) => hilrig_dyno::Wake::BusyPoll,
                        None => match unit_config.wake {
                            hilrig_config::UnitWake::Event => hilrig_dyno::Wake::Event,
                            hilrig_config::UnitWake::BusyPoll => hilrig_dyno::Wake::BusyPoll,
                        },
                    },
                    realtime: realtime.request(&unit_config.realtime),
                    inject,
                },
            )?;
            if let Some(path) = result {
                std::fs::write(&path, serde_json::to_string_pretty(&outcome)? + "\n")?;
            }
            eprintln!("dyno[{}]: unit '{unit}': {}", rig.name, outcome.message);
            Ok(outcome.exit_code)
        }
        Cmd::Bridge {
            config,
            host,
            start_timeout,
            result,
        } => {
            hilrig_runtime::shutdown::terminate_with_parent();
            let rig = match load(&config) {
                Ok(r) => r,
                Err(code) => return Ok(code),
            };
            if let Err(e) = hilrig_bridge::role(&rig, &host) {
                eprintln!("hilrig: {e:#}");
                return Ok(exit::CONFIG);
            }
            let outcome = hilrig_bridge::run(
                &rig,
                &hilrig_bridge::BridgeOptions {
                    host: host.clone(),
                    start_timeout_s: start_timeout,
                },
            )?;
            if let Some(path) = result {
                std::fs::write(&path, serde_json::to_string_pretty(&outcome)? + "\n")?;
            }
            eprintln!(
                "bridge[{}]: host '{host}': {} ({} messages down, {} up, {} refused)",
                rig.name, outcome.message, outcome.down, outcome.up, outcome.refused
            );
            Ok(outcome.exit_code)
        }
        Cmd::Log {
            rig,
            out,
            config,
            attach_timeout,
            buffer_samples,
            result,
            live,
        } => {
            use hilrig_ipc_schema::recording::meta;
            let mut metadata = vec![
                (
                    meta::SOFTWARE_VERSION.to_string(),
                    format!("hilrig {}", env!("CARGO_PKG_VERSION")),
                ),
                (
                    meta::SCHEMA_VERSION.to_string(),
                    hilrig_ipc_schema::SCHEMA_VERSION.to_string(),
                ),
                (meta::HOST.to_string(), hostname()),
                (meta::START_TIME_UNIX_S.to_string(), unix_time_s()),
            ];
            if let Some(spec) = &config {
                match hilrig_config::load(spec) {
                    Ok(r) => {
                        metadata.push((meta::CONFIG.to_string(), r.source.label.clone()));
                        metadata.push((meta::CONFIG_TEXT.to_string(), r.source.text.clone()));
                    }
                    Err(e) => eprintln!("logger: config '{spec}' not stored: {e}"),
                }
            }
            let report = match hilrig_logger::run(&hilrig_logger::LoggerOptions {
                rig: rig.clone(),
                out: out.clone(),
                attach_timeout_s: attach_timeout,
                idle_timeout_s: 10.0,
                metadata,
                buffer_samples: buffer_samples as usize,
                live: live.options(),
            }) {
                Ok(report) => report,
                Err(e) if e.is::<hilrig_logger::LiveBindError>() => {
                    eprintln!("logger[{rig}]: {e}");
                    return Ok(exit::CONFIG);
                }
                Err(e) => return Err(e),
            };
            let written: u64 = report.written.iter().map(|(_, n)| n).sum();
            let dropped: u64 = report.dropped.iter().map(|(_, n)| n).sum();
            eprintln!(
                "logger[{rig}]: {written} messages written to {} ({}); {dropped} samples lost",
                out.display(),
                report.end_reason
            );
            for (topic, n) in report.dropped.iter().filter(|(_, n)| *n > 0) {
                eprintln!("logger[{rig}]:   {topic}: {n} samples lost");
            }
            if let Some(path) = result {
                std::fs::write(
                    &path,
                    serde_json::to_string_pretty(&report.to_json())? + "\n",
                )?;
            }
            if let Some(l) = &report.live {
                eprintln!(
                    "logger[{rig}]: live view {}: {} samples forwarded, {} sent to clients, {} dropped by the live view only (queue full)",
                    l.url, l.forwarded, l.served, l.dropped
                );
            }
            Ok(exit::OK)
        }
        Cmd::Export { recording, csv } => {
            let dir = csv.unwrap_or_else(|| beside(&recording, "csv"));
            Ok(data_product(hilrig_report::export_command(
                &recording, &dir,
            )))
        }
        Cmd::Report { recording, out } => {
            let dir = out.unwrap_or_else(|| beside(&recording, ""));
            Ok(data_product(hilrig_report::report_command(
                &recording, &dir,
            )))
        }
        Cmd::Stop {
            rig,
            estop,
            timeout,
        } => {
            if !(timeout.is_finite() && timeout > 0.0) {
                eprintln!("hilrig: --timeout must be a positive number of seconds");
                return Ok(exit::CONFIG);
            }
            let command = if estop {
                hilrig_plant::ControlCommand::Estop
            } else {
                hilrig_plant::ControlCommand::Stop
            };
            Ok(control_request(&rig, command, timeout))
        }
        Cmd::Start { rig, timeout } => {
            if !(timeout.is_finite() && timeout > 0.0) {
                eprintln!("hilrig: --timeout must be a positive number of seconds");
                return Ok(exit::CONFIG);
            }
            Ok(control_request(
                &rig,
                hilrig_plant::ControlCommand::Start,
                timeout,
            ))
        }
        Cmd::Identify {
            config,
            record,
            out,
            tracking,
            shaft_speeds,
            split,
        } => Ok(identify_command(
            &config,
            &record,
            out,
            tracking,
            shaft_speeds,
            split,
        )),
        Cmd::Replay { recording, config } => {
            match hilrig_replay::replay(&recording, config.as_deref()) {
                Ok(r) => match r.first_difference {
                    None => {
                        println!(
                            "hilrig: {}: replayed {} ticks: all {} values identical, bit for bit",
                            recording.display(),
                            r.ticks,
                            r.values_compared
                        );
                        Ok(exit::OK)
                    }
                    Some(d) => {
                        println!(
                            "hilrig: {}: first difference at tick {}: {} {}: recorded {:?}, replayed {:?} ({} values matched before it)",
                            recording.display(),
                            d.tick,
                            d.topic,
                            d.field,
                            d.recorded,
                            d.replayed,
                            r.values_compared - 1
                        );
                        Ok(exit::FAULT)
                    }
                },
                Err(e) => {
                    eprintln!("hilrig: {e}");
                    Ok(exit::CONFIG)
                }
            }
        }
        Cmd::Check { config } => {
            let rig = match load(&config) {
                Ok(r) => r,
                Err(code) => return Ok(code),
            };
            println!(
                "{}: rig '{}' is valid: {} mode at {} Hz, {} kg, {} axle(s), {} unit(s), config hash {:016x}",
                rig.source.label,
                rig.name,
                rig.mode.name(),
                rig.rate_hz,
                rig.vehicle.mass_kg,
                rig.axles.len(),
                rig.units.len(),
                rig.source.hash
            );
            for axle in &rig.axles {
                let unit = axle.unit.map(|u| &rig.units[u]);
                println!(
                    "  axle {:<8} unit {}",
                    axle.id,
                    unit.map_or("(undriven)".to_string(), |u| {
                        let place = match (&u.backend, &u.host) {
                            (hilrig_config::Backend::Virtual(_), _) => {
                                "virtual: the plant runs it".to_string()
                            }
                            (hilrig_config::Backend::Can(c), _) => {
                                format!("CAN, interface {}", c.interface_name())
                            }
                            (_, Some(host)) if rig.is_remote(u) => {
                                format!("simulated stand on host {host}")
                            }
                            _ => "simulated stand".to_string(),
                        };
                        format!("{:<8} ({place})", u.id)
                    })
                );
            }
            if let Some(e) = &rig.energy {
                println!(
                    "  energy: genset {:.0} kW, DC link {:.0} V ({:.0}–{:.0} V, {:.1} mF), {}, {}, {}",
                    e.genset.max_power_w / 1e3,
                    e.dc_link.nominal_voltage_v,
                    e.dc_link.min_voltage_v,
                    e.dc_link.max_voltage_v,
                    e.dc_link.capacitance_f * 1e3,
                    match &e.storage {
                        None => "no storage".to_string(),
                        Some(hilrig_model::energy::StorageParams::Battery(_)) => {
                            "a battery".to_string()
                        }
                        Some(hilrig_model::energy::StorageParams::Supercap(c)) => {
                            format!("a {:.2} F supercapacitor bank", c.capacitance_f)
                        }
                    },
                    e.brake_resistor
                        .as_ref()
                        .map_or("no brake resistor".to_string(), |b| format!(
                            "brake resistor {:.0} kW",
                            b.max_power_w / 1e3
                        )),
                    match e.power_flow.mode {
                        hilrig_model::energy::DispatchMode::PowerFlow => "power-flow controller",
                        hilrig_model::energy::DispatchMode::OpenLoop => {
                            "open loop (no controller)"
                        }
                    }
                );
            }
            Ok(exit::OK)
        }
    }
}

/// `hilrig identify`: reads the record, runs the duplicate, writes the outputs, prints the
/// tracking and (when the record had them) torque errors; returns the exit code.
fn identify_command(
    config: &str,
    record: &std::path::Path,
    out: Option<PathBuf>,
    tracking: TrackingArg,
    shaft_speeds: ShaftSpeedArg,
    split: Option<Vec<f64>>,
) -> i32 {
    use hilrig_identify::{IdentifyError, IdentifyOptions, Record, ShaftSpeedSource, Tracking};
    let run = move || -> Result<(hilrig_identify::Identification, PathBuf), IdentifyError> {
        let rig = hilrig_identify::load_rig(config)?;
        let path = record;
        let record = if path.extension().is_some_and(|e| e == "mcap") {
            let rec = hilrig_report::recording::Recording::open(path)?;
            let source = match shaft_speeds {
                ShaftSpeedArg::Measured => ShaftSpeedSource::Measured,
                ShaftSpeedArg::Commanded => ShaftSpeedSource::PlantModel,
            };
            Record::from_recording_with(&rec, source)?
        } else {
            Record::from_csv_file(path)?
        };
        let options = IdentifyOptions {
            tracking: match tracking {
                TrackingArg::Auto => Tracking::Auto,
                TrackingArg::Speed => Tracking::Speed,
                TrackingArg::ShaftSpeeds => Tracking::ShaftSpeeds,
            },
            torque_split: split,
            ..IdentifyOptions::default()
        };
        let id = hilrig_identify::identify(&rig, &record, &options)?;
        let dir = out.clone().unwrap_or_else(|| beside(path, ""));
        let csv = id.write_csv(&dir)?;
        let json = dir.join("identify.json");
        std::fs::write(
            &json,
            serde_json::to_string_pretty(&id.summary_json()).unwrap_or_default() + "\n",
        )
        .map_err(|e| IdentifyError::Write {
            path: json.clone(),
            error: e,
        })?;
        Ok((id, csv))
    };
    match run() {
        Ok((id, csv)) => {
            let s = id.summary();
            println!(
                "hilrig: identified {} ({} tracking, {:.1} s): speed tracked to {:.3} % rms",
                s.origin, s.tracking, s.duration_s, s.speed_tracking.rms_error_pct
            );
            for a in &s.axles {
                let error = a
                    .torque_error
                    .as_ref()
                    .and_then(|e| e.rms_error_pct_of_peak)
                    .map_or(String::new(), |pct| {
                        format!("; vs the recorded torque: {pct:.2} % of peak rms")
                    });
                println!(
                    "  axle {:<8} max |shaft torque| {:.1} N·m, shaft energy {:.1} kJ{error}",
                    a.id,
                    a.max_abs_shaft_torque_nm,
                    a.shaft_energy_j / 1e3
                );
            }
            println!("  wrote {} and identify.json", csv.display());
            exit::OK
        }
        Err(e) => {
            eprintln!("hilrig: {e}");
            match e {
                IdentifyError::Diverged { .. } => exit::FAULT,
                IdentifyError::Write { .. } => exit::INTERNAL,
                _ => exit::CONFIG,
            }
        }
    }
}

/// Sends one control request and prints the answer; the exit code of `hilrig stop/start`.
fn control_request(rig: &str, command: hilrig_plant::ControlCommand, timeout_s: f64) -> i32 {
    match hilrig_plant::request(rig, command, std::time::Duration::from_secs_f64(timeout_s)) {
        Ok(answer) if answer.accepted => {
            println!("hilrig: rig '{rig}': {}", answer.message);
            exit::OK
        }
        Ok(answer) => {
            eprintln!("hilrig: rig '{rig}': refused: {}", answer.message);
            exit::FAULT
        }
        Err(e @ hilrig_plant::ControlError::NoPlant(_)) => {
            eprintln!("hilrig: {e}");
            exit::CONFIG
        }
        Err(e) => {
            eprintln!("hilrig: {e}");
            exit::INTERNAL
        }
    }
}

/// `name` in the folder of `file` (the folder itself for an empty name).
fn beside(file: &std::path::Path, name: &str) -> PathBuf {
    let dir = match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if name.is_empty() { dir } else { dir.join(name) }
}

/// Exit code of `hilrig export` / `hilrig report`, printing the failure if any.
fn data_product<T>(result: Result<T, hilrig_report::Failure>) -> i32 {
    match result {
        Ok(_) => exit::OK,
        Err(e) => {
            eprintln!("hilrig: {e}");
            match e {
                hilrig_report::Failure::Usage(_) => exit::CONFIG,
                hilrig_report::Failure::Internal(_) => exit::INTERNAL,
            }
        }
    }
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

fn unix_time_s() -> String {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| format!("{:.3}", d.as_secs_f64()))
        .unwrap_or_default()
}
