//! The `hilrig` command line: every subcommand, flag, default and help text, and nothing else.
//!
//! Kept apart from what the commands do so that the grammar reads in one place and a test can
//! parse command lines without running them. This file depends only on the crates the `hilrig`
//! package links (clap and the libraries whose types the flags produce), never on the rest of
//! the binary, so a test in `tests/` can include it as a module:
//!
//! ```ignore
//! #[path = "../../processes/hilrig/args.rs"]
//! #[allow(dead_code)]
//! mod args;
//! let parsed = args::parse_only(["hilrig", "run", "builtin:awd-car"]);
//! ```
//!
//! Where a flag picks one of a library's enum values (`--mode`, `--wake`, `--tracking`,
//! `--shaft-speeds`, `--overrun-policy`), the parser produces that library's own enum: the
//! command line has no enums of its own to convert.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use hilrig_config::{Mode, OverrunPolicy, UnitWake};
use hilrig_identify::{ShaftSpeedSource, Tracking};
use hilrig_report::recording::ReadMode;
use std::path::PathBuf;

/// Parses `argv` (its first item is the program name) as `hilrig` would, without running
/// anything: `Err` carries clap's message (and, for `--help` / `--version`, the text clap would
/// print).
pub fn parse_only<I, T>(argv: I) -> Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    Cli::try_parse_from(argv)
}

#[derive(Parser, Debug)]
#[command(
    name = "hilrig",
    version,
    about = "Hardware-in-the-loop runtime for multi-axle powertrain test rigs",
    long_about = "Hardware-in-the-loop runtime for multi-axle powertrain test rigs.\n\n\
        Without a subcommand, runs the built-in default rig (`hilrig run`).\n\n\
        Exit codes: 0 completed, 1 fault, 2 bad usage or config, 3 stopped by a signal, 4 internal error."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Cmd>,
}

impl Cli {
    /// The subcommand given, or `hilrig run` with its defaults when none was.
    pub fn command_or_run(self) -> Cmd {
        self.command.unwrap_or_else(|| {
            Cli::parse_from(["hilrig", "run"])
                .command
                .expect("`hilrig run` parses")
        })
    }
}

#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Run a whole rig here: plant, one dyno process per unit, and a logger.
    Run(RunArgs),
    /// Run a test plan on a whole rig, as `run` does: the plan's steps drive the vehicle,
    /// its measures and checks give a verdict (summary.json `test`).
    ///
    /// Exit codes: 0 the plan passed, 5 it ran on a healthy rig and failed, 1 the rig
    /// faulted, 2 bad plan or config (nothing started), 3 stopped by a signal, 4 internal
    /// error.
    Test(TestArgs),
    /// Run the plant (the virtual vehicle) of a rig.
    Plant(PlantArgs),
    /// Run the dyno process of one unit (one stand).
    Dyno(DynoArgs),
    /// Carry a rig's unit services between this host and the others over Zenoh (one bridge
    /// per host, for units on other computers than the plant's: `[[unit]] host`).
    ///
    /// On the plant's host it stands in for the remote units; on a unit's host it stands in
    /// for the plant. Exit codes: 0 the rig ended and everything was relayed, 1 a link or a
    /// unit was lost (or the other host runs another hilrig schema), 2 bad config or host,
    /// 3 stopped by a signal, 4 internal error.
    Bridge(BridgeArgs),
    /// Attach to a running rig and record it to MCAP.
    Log(LogArgs),
    /// Stop a running rig: a controlled stop (units to zero torque, the vehicle braked to
    /// standstill, then stopped), or with --estop an immediate torque-off.
    ///
    /// Exit codes: 0 the plant took the request, 1 it refused it (the rig had already ended),
    /// 2 no plant runs that rig, 4 the plant did not answer.
    Stop(StopArgs),
    /// Start a rig whose plant holds it armed (`hilrig plant --hold`): every unit has said
    /// hello; the plant starts ticking.
    ///
    /// Exit codes: 0 the plant took the request, 1 it refused it (not armed), 2 no plant runs
    /// that rig, 4 the plant did not answer.
    Start(StartArgs),
    /// Change run-time parameters of a running rig at its next tick boundary:
    /// `hilrig set --rig NAME friction_scale=0.6 wind_mps=-5`. Recorded on `/rig/events`
    /// (key, old, new, who), applied again by `hilrig replay` at the same ticks.
    ///
    /// Exit codes: 0 the plant took every change, 1 it refused one (unknown key, out of range,
    /// rig ended), 2 no plant runs that rig or a malformed KEY=VALUE, 4 the plant did not
    /// answer.
    Set(SetArgs),
    /// Check a rig config and print what it describes; starts nothing.
    Check(CheckArgs),
    /// Make the link's credentials for a rig's hosts: a rig CA certificate (its key is not
    /// kept) and one certificate and private key (mode 0600) per [[host]], naming its listen
    /// addresses. Prints the [[host]] keys to add.
    ///
    /// Exit codes: 0 written, 2 bad config or a file that exists already, 4 cannot write.
    Credentials(CredentialsArgs),
    /// Export a recording as CSV: one file per topic, headers with units (`speed [m/s]`).
    Export(ExportArgs),
    /// Identify what a recorded test did not measure: a virtual duplicate of the vehicle
    /// tracks the record (vehicle speed, or each axle's shaft speed) through controllers and
    /// reconstructs each axle's shaft torque, power, slip and normal load; the inverse-dynamics
    /// torque is computed beside it. Writes identified.csv and identify.json.
    ///
    /// Exit codes: 0 done, 1 the duplicate could not follow the record, 2 bad input, 4 cannot
    /// write the output.
    Identify(IdentifyArgs),
    /// Re-run a recording through the plant, without any dyno process, and check that every
    /// command and state it computes equals the recorded one, bit for bit.
    ///
    /// Exit codes: 0 identical, 1 a difference (the first one is printed: tick, topic, field),
    /// 2 bad input (not a hilrig recording, lost samples, no config).
    Replay(ReplayArgs),
    /// Write a self-contained HTML report of a recording: metrics table and SVG plots.
    Report(ReportArgs),
}

// `hilrig run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Rig config (TOML path or builtin:NAME); default: the built-in 2-axle AWD car.
    pub config: Option<String>,
    /// Output folder for run.mcap, summary.json and the processes' logs.
    #[arg(long, default_value = "runs/latest")]
    pub out: PathBuf,
    /// Override the config's [rig] mode.
    #[arg(long, value_parser = one_of(MODES))]
    pub mode: Option<Mode>,
    /// Do not start a logger.
    #[arg(long, conflicts_with = "live")]
    pub no_log: bool,
    #[command(flatten)]
    pub live: LiveArgs,
    /// Fault injection (the fault-injection suite): UNIT:KIND@TICK[+COUNT], passed to that
    /// unit's dyno as --inject. Never on a real rig.
    #[arg(long, value_parser = parse_run_inject, hide = true)]
    pub inject: Vec<(String, String)>,
}

// `hilrig test`.
#[derive(clap::Args, Debug)]
pub struct TestArgs {
    /// The test plan (TOML).
    pub plan: PathBuf,
    /// The rig to run it on, overriding the plan's `[plan] rig` (a config path or
    /// `builtin:NAME`).
    #[arg(long)]
    pub rig: Option<String>,
    /// Output folder: run.mcap, summary.json (with `test`), the processes' logs.
    #[arg(long, default_value = "runs/latest")]
    pub out: PathBuf,
    /// Override the config's mode.
    #[arg(long, value_parser = one_of(MODES))]
    pub mode: Option<Mode>,
    /// Run without a logger (no recording).
    #[arg(long)]
    pub no_log: bool,
    /// Also write the verdict as JUnit XML: one test suite for the plan, one test case per
    /// check (a failure carries its value, bounds and step), one per step that timed out.
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
}

// `hilrig plant`.
#[derive(clap::Args, Debug)]
pub struct PlantArgs {
    /// Rig config (TOML path or builtin:NAME).
    pub config: String,
    /// Override the config's [rig] mode.
    #[arg(long, value_parser = one_of(MODES))]
    pub mode: Option<Mode>,
    /// Wait for a logger, and in lockstep never outrun it.
    #[arg(long)]
    pub wait_logger: bool,
    /// Write the plant's report (JSON) here.
    #[arg(long)]
    pub result: Option<PathBuf>,
    /// Seconds to wait for every unit's hello.
    #[arg(long, default_value_t = 30.0)]
    pub hello_timeout: f64,
    /// Hold the rig armed once every unit has said hello, until `hilrig start --rig NAME`;
    /// a unit that dies meanwhile may be restarted and rejoins.
    #[arg(long)]
    pub hold: bool,
    /// When missed periods fault the rig: count, consecutive:N or budget:N (default: the
    /// config's [timing] overrun_policy).
    #[arg(long, value_parser = str::parse::<OverrunPolicy>)]
    pub overrun_policy: Option<OverrunPolicy>,
    /// Busy-wait this many µs before each deadline instead of sleeping to it (default: the
    /// config's [timing] spin_us).
    #[arg(long)]
    pub spin_us: Option<u64>,
    #[command(flatten)]
    pub realtime: RealtimeArgs,
    /// Fault injection, for proving the verdict on a plant slower than its period: ticks TICK
    /// to TICK+COUNT-1 last three periods longer (stall@TICK[+COUNT]). Never on a real rig.
    #[arg(long, value_parser = hilrig_plant::PlantInject::parse, hide = true)]
    pub inject: Option<hilrig_plant::PlantInject>,
    /// Run this test plan instead of the config's cycle: its steps drive the vehicle, the run
    /// ends with its last step, and its results go into the report (`hilrig test` passes it).
    #[arg(long, value_name = "PLAN.toml")]
    pub plan: Option<PathBuf>,
}

// `hilrig dyno`.
#[derive(clap::Args, Debug)]
pub struct DynoArgs {
    /// Rig config (TOML path or builtin:NAME).
    pub config: String,
    /// Unit id, as in the config's [[unit]] id.
    #[arg(long)]
    pub unit: String,
    /// Seconds to wait for the plant's first command.
    #[arg(long, default_value_t = 60.0)]
    pub start_timeout: f64,
    /// How to wait for the plant's commands (default: the unit's `wake` in the config).
    #[arg(long, value_parser = one_of(WAKES))]
    pub wake: Option<UnitWake>,
    /// Write the unit's report (JSON) here.
    #[arg(long)]
    pub result: Option<PathBuf>,
    #[command(flatten)]
    pub realtime: RealtimeArgs,
    /// Fault injection, for proving the plant's supervision: break this unit's answers
    /// from command tick TICK on, COUNT of them (KIND@TICK[+COUNT]; KIND: nan-torque,
    /// inf-torque, neg-inf-speed, over-torque, past-echo, schema). Never on a real rig.
    #[arg(long, value_parser = hilrig_dyno::Inject::parse, hide = true)]
    pub inject: Option<hilrig_dyno::Inject>,
}

// `hilrig bridge`.
#[derive(clap::Args, Debug)]
pub struct BridgeArgs {
    /// Rig config (TOML path or builtin:NAME); every host loads the same file.
    pub config: String,
    /// This host, as the config's [[host]] name.
    #[arg(long)]
    pub host: String,
    /// Seconds to wait for anything to relay.
    #[arg(long, default_value_t = 60.0)]
    pub start_timeout: f64,
    /// Write the bridge's outcome (JSON) here.
    #[arg(long)]
    pub result: Option<PathBuf>,
}

// `hilrig log`.
#[derive(clap::Args, Debug)]
pub struct LogArgs {
    /// Rig name ([rig] name in its config).
    #[arg(long, value_parser = rig_name)]
    pub rig: String,
    /// Output MCAP file.
    #[arg(long, default_value = "hilrig.mcap")]
    pub out: PathBuf,
    /// Rig config to store in the recording's metadata (optional).
    #[arg(long)]
    pub config: Option<String>,
    /// The test plan the rig runs, stored in the recording's metadata so that `hilrig replay`
    /// runs the same steps (`hilrig test` passes it).
    #[arg(long, value_name = "PLAN.toml")]
    pub plan: Option<PathBuf>,
    /// Seconds to wait for the rig's plant to appear.
    #[arg(long, default_value_t = 60.0)]
    pub attach_timeout: f64,
    /// Samples per topic the logger may fall behind before it loses the oldest (at most
    /// the rig's subscriber buffer, 2048).
    #[arg(long, default_value_t = hilrig_ipc_schema::SUBSCRIBER_BUFFER as u64,
          value_parser = clap::value_parser!(u64).range(1..=hilrig_ipc_schema::SUBSCRIBER_BUFFER as u64))]
    pub buffer_samples: u64,
    /// Write what was recorded and lost per topic (JSON) here.
    #[arg(long)]
    pub result: Option<PathBuf>,
    #[command(flatten)]
    pub live: LiveArgs,
}

// `hilrig stop`.
#[derive(clap::Args, Debug)]
pub struct StopArgs {
    /// Rig name ([rig] name in its config).
    #[arg(long, value_parser = rig_name)]
    pub rig: String,
    /// Immediate torque-off instead of a controlled stop: every unit brings its stand to its
    /// safe state at once.
    #[arg(long)]
    pub estop: bool,
    /// Seconds to wait for the plant's answer.
    #[arg(long, default_value_t = 2.0)]
    pub timeout: f64,
}

// `hilrig set`.
#[derive(clap::Args, Debug)]
pub struct SetArgs {
    /// Rig name ([rig] name in its config).
    #[arg(long, value_parser = rig_name)]
    pub rig: String,
    /// KEY=VALUE: friction_scale (0..1), road_load_scale (0..2), wind_mps (m/s, + tail wind).
    #[arg(required = true)]
    pub settings: Vec<String>,
    /// Seconds to wait for the plant's answer.
    #[arg(long, default_value_t = 2.0)]
    pub timeout: f64,
}

// `hilrig start`.
#[derive(clap::Args, Debug)]
pub struct StartArgs {
    /// Rig name ([rig] name in its config).
    #[arg(long, value_parser = rig_name)]
    pub rig: String,
    /// Seconds to wait for the plant's answer.
    #[arg(long, default_value_t = 2.0)]
    pub timeout: f64,
}

// `hilrig check`.
#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Rig config (TOML path or builtin:NAME).
    pub config: String,
    /// Check the credential files of this [[host]] only (each machine holds only its own
    /// private key); default: every host's.
    #[arg(long)]
    pub host: Option<String>,
}

// `hilrig credentials`.
#[derive(clap::Args, Debug)]
pub struct CredentialsArgs {
    /// Rig config (TOML path) whose [[host]] tables to make credentials for.
    pub config: PathBuf,
    /// Folder to write them to (created; existing files are never overwritten).
    #[arg(long)]
    pub out: PathBuf,
}

// `hilrig export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The recording (run.mcap); a truncated one is read up to its last complete chunk.
    pub recording: PathBuf,
    /// Output folder (default: `csv/` beside the recording).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Reading a recording damaged before its end.
    #[command(flatten)]
    pub salvage: SalvageArgs,
}

// `hilrig identify`.
#[derive(clap::Args, Debug)]
pub struct IdentifyArgs {
    /// Rig config of the tested vehicle (TOML path or builtin:NAME).
    pub config: String,
    /// The record: a hilrig recording (.mcap) or a CSV with a time column and a speed
    /// column with units in the header (`time [s]`, `speed [km/h]`, `mph`, `speed_mps`),
    /// optionally `shaft_speed_<axle> [rad/s]` or `[rpm]` columns.
    #[arg(long)]
    pub record: PathBuf,
    /// Output folder (default: beside the record).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// What the duplicate tracks.
    #[arg(long, value_parser = one_of(TRACKINGS), default_value = "auto")]
    pub tracking: Tracking,
    /// From a hilrig recording: the shaft speeds the plant commanded (its virtual wheels',
    /// what the duplicate models), or the ones the stands measured (with their tracking error).
    #[arg(long, value_parser = one_of(SHAFT_SPEED_SOURCES), default_value = "commanded")]
    pub shaft_speeds: ShaftSpeedSource,
    /// Torque split for speed-only tracking: one share per axle in config order, e.g.
    /// `0.46,0.54` (default: by each axle's unit peak torque).
    #[arg(long, value_delimiter = ',')]
    pub split: Option<Vec<f64>>,
    /// Reading a recording damaged before its end.
    #[command(flatten)]
    pub salvage: SalvageArgs,
}

// `hilrig replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The recording (run.mcap).
    pub recording: PathBuf,
    /// The rig config, instead of the text the recording holds (must have the same hash).
    #[arg(long)]
    pub config: Option<String>,
    /// Reading a recording damaged before its end.
    #[command(flatten)]
    pub salvage: SalvageArgs,
}

// `hilrig report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// The recording (run.mcap); a truncated one is read up to its last complete chunk.
    pub recording: PathBuf,
    /// Output folder for report.html (default: the recording's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Reading a recording damaged before its end.
    #[command(flatten)]
    pub salvage: SalvageArgs,
}

/// `--salvage`, shared by the commands that read a recording (export, identify, replay,
/// report).
#[derive(clap::Args, Clone, Debug)]
pub struct SalvageArgs {
    /// Read a recording that is corrupt before its end anyway: damaged regions are skipped and
    /// the command says what it read and skipped. Without it a corrupt recording is refused
    /// (exit 2); a truncated one (a torn tail) is read up to the cut either way.
    #[arg(long)]
    pub salvage: bool,
}

impl SalvageArgs {
    /// How to read the recording.
    pub fn mode(&self) -> ReadMode {
        if self.salvage {
            ReadMode::Salvage
        } else {
            ReadMode::Strict
        }
    }
}

/// Real-time requests shared by the hard-timed roles.
#[derive(clap::Args, Clone, Debug)]
pub struct RealtimeArgs {
    /// Pin the loop thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Run the loop thread under SCHED_FIFO at this priority (1-99).
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub fifo: Option<i32>,
    /// Lock all memory (mlockall) so the loop never page-faults.
    #[arg(long)]
    pub mlock: bool,
}

/// The live view (Foxglove WebSocket) of a logger.
#[derive(clap::Args, Clone, Debug)]
pub struct LiveArgs {
    /// Also serve a live view over the Foxglove WebSocket protocol while recording (in the
    /// Foxglove app: Open connection → Foxglove WebSocket → the printed ws:// URL).
    #[arg(long)]
    pub live: bool,
    /// Address the live view listens on, IP:PORT (port 0: any free port). Loopback by default;
    /// another address lets other machines watch.
    #[arg(long, default_value = hilrig_logger::DEFAULT_LIVE_ADDR, requires = "live")]
    pub live_addr: std::net::SocketAddr,
    /// Highest rate per topic the live view sends, Hz of wall time (0: every sample; the rig
    /// status is never thinned).
    #[arg(long, default_value_t = hilrig_logger::DEFAULT_LIVE_RATE_HZ, value_parser = parse_rate,
        requires = "live")]
    pub live_rate_hz: f64,
}

/// One word a flag accepts: the word, its help line (empty: none), the value it stands for.
type Word<T> = (&'static str, &'static str, T);

/// `--mode`.
const MODES: &[Word<Mode>] = &[
    ("lockstep", "", Mode::Lockstep),
    ("realtime", "", Mode::Realtime),
];

/// `--wake`.
const WAKES: &[Word<UnitWake>] = &[
    ("event", "Block on the tick event", UnitWake::Event),
    (
        "busy-poll",
        "Spin on the command subscriber (isolated cores only)",
        UnitWake::BusyPoll,
    ),
];

/// `--tracking`.
const TRACKINGS: &[Word<Tracking>] = &[
    (
        "auto",
        "Shaft speeds when the record has every driven axle's, else vehicle speed",
        Tracking::Auto,
    ),
    (
        "speed",
        "Vehicle speed only, with an assumed torque split (`--split`)",
        Tracking::Speed,
    ),
    (
        "shaft-speeds",
        "Every driven axle's shaft speed",
        Tracking::ShaftSpeeds,
    ),
];

/// `--shaft-speeds`.
const SHAFT_SPEED_SOURCES: &[Word<ShaftSpeedSource>] = &[
    (
        "measured",
        "What the stands measured (the units' answers)",
        ShaftSpeedSource::Measured,
    ),
    (
        "commanded",
        "What the plant commanded (its virtual wheels' shaft speeds)",
        ShaftSpeedSource::PlantModel,
    ),
];

/// A parser for one of `words`: clap lists and checks the words (with their help lines) and
/// hands over the value the word stands for.
fn one_of<T>(words: &'static [Word<T>]) -> impl TypedValueParser<Value = T>
where
    T: Copy + Send + Sync + 'static,
{
    PossibleValuesParser::new(words.iter().map(|&(word, help, _)| {
        let value = PossibleValue::new(word);
        if help.is_empty() {
            value
        } else {
            value.help(help)
        }
    }))
    .map(move |word| {
        words
            .iter()
            .find(|(w, ..)| *w == word)
            .map(|&(.., value)| value)
            .expect("clap accepts only the listed words")
    })
}

/// A rig name, as a config's `[rig] name` must be (1 to 32 letters, digits, '-' or '_'):
/// anything else names no rig that could run.
fn rig_name(text: &str) -> Result<String, String> {
    let ok = (1..=32).contains(&text.len())
        && text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(text.to_string())
    } else {
        Err("a rig name is 1 to 32 letters, digits, '-' or '_' (its config's [rig] name)".into())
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

/// `UNIT:KIND@TICK[+COUNT]` for `hilrig run --inject`.
fn parse_run_inject(text: &str) -> Result<(String, String), String> {
    let (unit, spec) = text
        .split_once(':')
        .ok_or_else(|| format!("'{text}': use UNIT:KIND@TICK[+COUNT]"))?;
    hilrig_dyno::Inject::parse(spec)?;
    Ok((unit.to_string(), spec.to_string()))
}
