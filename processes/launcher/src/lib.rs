//! `hilrig run`: starts the plant, one dyno per unit and a logger as separate OS processes,
//! supervises them, tears them down, and writes `summary.json`.
//!
//! On a real rig each process is started where its machines are; this launcher is the
//! convenience for one machine (CI, development). It owns no shared memory itself: each child
//! creates and removes its own iceoryx2 resources, so teardown is the children's normal exit.
//!
//! Children run in their own process group (a terminal's Ctrl-C reaches only the launcher, which
//! then stops the plant first, so the plant can command every unit to its safe state while the
//! logger still records) and get SIGTERM if the launcher itself dies (`PR_SET_PDEATHSIG`).

#![warn(missing_docs)]

mod plan_log;
mod progress;
mod recorded;
mod summary;

use anyhow::{Context, Result};
use hilrig_config::{Mode, Rig};
use hilrig_results::{
    BridgeReport, DynoReport, LoggerReport, PlantReport, ProcessRecord, ResultFile, Summary,
};
use hilrig_runtime::exit::{self, Outcome};
use hilrig_runtime::shutdown;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How `hilrig run` was asked to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Config as given (`builtin:NAME` or a path); every child loads the same.
    pub config: String,
    /// Output folder for `run.mcap`, `summary.json` and the children's logs.
    pub out: PathBuf,
    /// Overrides the config's mode.
    pub mode: Option<Mode>,
    /// Start a logger (default yes).
    pub log: bool,
    /// The logger also serves a live view (Foxglove WebSocket); its address line goes to
    /// `logger.log` in the output folder.
    pub live: Option<LiveView>,
    /// Fault injection per unit id (`hilrig run --inject UNIT:KIND@TICK[+COUNT]`): passed to
    /// that unit's dyno as `--inject KIND@TICK[+COUNT]`. For the fault-injection suite.
    pub inject: Vec<(String, String)>,
    /// The `hilrig` executable to start the children with.
    pub exe: PathBuf,
    /// A test plan for the plant (`hilrig test`), an absolute path.
    pub plan: Option<PathBuf>,
}

/// `hilrig log --live`'s settings, passed on to the logger the run starts.
#[derive(Clone, Debug)]
pub struct LiveView {
    /// Address to listen on (port 0: any free port).
    pub addr: std::net::SocketAddr,
    /// Highest rate per topic, Hz (0: every sample).
    pub rate_hz: f64,
}

/// Time a child gets to exit by itself after the plant ended, before SIGTERM.
const GRACE_AFTER_PLANT: Duration = Duration::from_secs(3);
/// Time between SIGTERM and SIGKILL when tearing down.
const KILL_AFTER_TERM: Duration = Duration::from_millis(700);

struct Proc {
    role: &'static str,
    unit: Option<String>,
    child: Child,
    exit_code: Option<i32>,
    /// The signal that ended it, when one did (its `exit_code` is then 128 + it).
    signal: Option<i32>,
    /// This launcher sent it SIGKILL (it had not left within [`KILL_AFTER_TERM`] of SIGTERM).
    killed_here: bool,
    /// User + system CPU time the process used, s (known once it has exited).
    cpu_s: Option<f64>,
    log: PathBuf,
}

impl Proc {
    /// Reaps the child if it has exited, recording its exit code and CPU time.
    fn poll(&mut self) -> bool {
        if self.exit_code.is_none() {
            // wait4 instead of Child::try_wait: it also returns the child's resource usage.
            let mut status = 0;
            // SAFETY: rusage is plain data that wait4 fills; the pid is our own child's.
            let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
            let pid = unsafe {
                libc::wait4(
                    self.child.id() as i32,
                    &mut status,
                    libc::WNOHANG,
                    &mut usage,
                )
            };
            if pid == self.child.id() as i32 {
                use std::os::unix::process::ExitStatusExt;
                let status = std::process::ExitStatus::from_raw(status);
                self.exit_code = Some(exit_code_of(status));
                self.signal = status.signal();
                let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
                self.cpu_s = Some(seconds(usage.ru_utime) + seconds(usage.ru_stime));
            } else if pid < 0 {
                // Not our child any more (cannot happen unless reaped elsewhere): unknown code.
                self.exit_code = Some(-1);
            }
        }
        self.exit_code.is_some()
    }

    fn signal(&mut self, signal: i32) {
        if self.exit_code.is_none() {
            self.killed_here |= signal == libc::SIGKILL;
            // SAFETY: kill() on our own child's pid has no memory effects.
            unsafe { libc::kill(self.child.id() as i32, signal) };
        }
    }

    /// `plant`, `dyno 'front'`, …
    fn who(&self) -> String {
        match &self.unit {
            Some(u) => format!("{} '{u}'", self.role),
            None => self.role.to_string(),
        }
    }

    /// How it ended and why, for a fault line: the signal that killed it (and who sent it, when
    /// it was this launcher), or its exit code with the last line of its log (every hilrig
    /// process ends its log with its reason).
    fn ending(&self) -> String {
        let code = self.exit_code.unwrap_or(-1);
        if let Some(signal) = self.signal {
            let by = if self.killed_here && signal == libc::SIGKILL {
                " by hilrig run: it had not exited within 0.7 s of SIGTERM"
            } else {
                ""
            };
            return format!("exited (killed by signal {signal}{by})");
        }
        match tail(&self.log, 1) {
            last if last.trim().is_empty() => format!(
                "exited with code {code} ({}), its log {} empty",
                exit::word(code),
                self.log.display()
            ),
            last => format!("exited with code {code} ({}): {last}", exit::word(code)),
        }
    }
}

fn exit_code_of(status: std::process::ExitStatus) -> i32 {
    use std::os::unix::process::ExitStatusExt;
    status
        .code()
        .unwrap_or_else(|| 128 + status.signal().unwrap_or(0))
}

fn spawn(
    exe: &Path,
    role: &'static str,
    unit: Option<&str>,
    args: &[String],
    out: &Path,
) -> Result<Proc> {
    let log_name = match unit {
        Some(u) => format!("{role}-{u}.log"),
        None => format!("{role}.log"),
    };
    let log = out.join(log_name);
    let file = std::fs::File::create(&log)
        .with_context(|| format!("cannot create '{}'", log.display()))?;
    let mut command = Command::new(exe);
    command
        .args(args)
        .stdin(Stdio::null())
        .stdout(file.try_clone()?)
        .stderr(file);
    // SAFETY: only async-signal-safe calls (setpgid, prctl) between fork and exec.
    unsafe {
        command.pre_exec(|| {
            libc::setpgid(0, 0);
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            Ok(())
        });
    }
    let child = command
        .spawn()
        .with_context(|| format!("cannot start {} ({role})", exe.display()))?;
    Ok(Proc {
        role,
        unit: unit.map(str::to_string),
        child,
        exit_code: None,
        signal: None,
        killed_here: false,
        cpu_s: None,
        log,
    })
}

/// The logger's line that names its live view's address, once it is in its log.
fn live_view_line(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    let line = text.lines().find(|l| l.contains("live view on "))?;
    Some(
        line.split_once(": ")
            .map_or(line, |(_, rest)| rest)
            .to_string(),
    )
}

/// The last lines of a child's log, for the human summary.
fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// The children, all exited, and how the run was ended.
struct Ended<'p> {
    procs: &'p [Proc],
    /// The signal that stopped `hilrig run`, if one did.
    aborted_by: Option<i32>,
    /// This launcher told the children to stop (a signal, or teardown after the plant ended).
    told_to_stop: bool,
    wall_time_s: f64,
}

impl Ended<'_> {
    /// The summary from the plant's report (or the `recording`, when the plant left none) and
    /// every child's exit: a child that failed on its own makes the run a fault, named with its
    /// cause.
    fn summary(
        &self,
        rig: &Rig,
        mode: Mode,
        plant_report: &Path,
        recording: Option<&Path>,
    ) -> Summary {
        let processes: Vec<ProcessRecord> = self
            .procs
            .iter()
            .map(|p| ProcessRecord {
                role: p.role.to_string(),
                unit: p.unit.clone(),
                pid: p.child.id(),
                exit_code: p.exit_code.unwrap_or(-1),
                cpu_s: p.cpu_s,
            })
            .collect();
        let mut summary = summary::assemble(
            rig,
            mode,
            plant_report,
            processes,
            recording,
            self.wall_time_s,
        );
        if let Some(signal) = self.aborted_by {
            if summary.outcome == Outcome::Completed {
                summary.outcome = Outcome::Aborted;
            }
            summary.end_reason = format!("hilrig run stopped by signal {signal}");
        }
        // The plant first: when it died, it is the cause of what its units did next.
        let plant_first = self
            .procs
            .iter()
            .filter(|p| p.role == "plant")
            .chain(self.procs.iter().filter(|p| p.role != "plant"));
        for p in plant_first {
            if self.failed_on_its_own(p, summary.outcome) {
                summary.add_fault(format!("{} {}", p.who(), p.ending()));
            }
        }
        summary
    }

    /// Whether child `p` ended in a way nobody asked for: not 0, and not the stop this launcher
    /// asked for (a plant stopped on request exits "aborted" after a clean stop).
    fn failed_on_its_own(&self, p: &Proc, outcome: Outcome) -> bool {
        let code = p.exit_code.unwrap_or(-1);
        let stopped_on_request =
            p.role == "plant" && code == exit::ABORTED && outcome == Outcome::Aborted;
        let asked = self.told_to_stop && (code == exit::ABORTED || p.signal == Some(libc::SIGTERM));
        code != exit::OK && !stopped_on_request && !asked
    }
}

/// Runs the rig; returns the summary (already written to `out/summary.json`) and the exit code.
pub fn run(rig: &Rig, options: &RunOptions) -> Result<(Summary, i32)> {
    let started = Instant::now();
    let stolen_at_start = hilrig_runtime::realtime::cpu_stolen_ms();
    std::fs::create_dir_all(&options.out).with_context(|| {
        format!(
            "cannot create the output folder '{}'",
            options.out.display()
        )
    })?;
    // Absolute, so summary.json's `mcap` path works from any folder.
    let out_dir = options
        .out
        .canonicalize()
        .unwrap_or_else(|_| options.out.clone());
    let mcap = out_dir.join("run.mcap");
    if options.log {
        // The logger writes it anew; an earlier run's file must not pass for this run's when
        // the logger dies before it creates its own.
        let _ = std::fs::remove_file(&mcap);
    }
    let plant_report = options.out.join(PlantReport::FILE_NAME);
    let _ = std::fs::remove_file(&plant_report);
    for unit in &rig.units {
        let _ = std::fs::remove_file(out_dir.join(DynoReport::file_name(&unit.id)));
    }
    let _ = std::fs::remove_file(out_dir.join(LoggerReport::FILE_NAME));
    let mode = options.mode.unwrap_or(rig.mode);
    shutdown::install();
    // What a crashed run left behind goes before anything starts, so the children do not race
    // each other cleaning it up.
    hilrig_runtime::node::cleanup_dead_nodes()?;

    let mut procs: Vec<Proc> = Vec::new();
    if options.log {
        let mut logger_args = vec![
            "log".into(),
            "--rig".into(),
            rig.name.clone(),
            "--out".into(),
            mcap.display().to_string(),
            "--config".into(),
            options.config.clone(),
            "--result".into(),
            out_dir.join(LoggerReport::FILE_NAME).display().to_string(),
        ];
        if let Some(plan) = &options.plan {
            logger_args.extend(["--plan".into(), plan.display().to_string()]);
        }
        if let Some(live) = &options.live {
            logger_args.extend([
                "--live".into(),
                "--live-addr".into(),
                live.addr.to_string(),
                "--live-rate-hz".into(),
                live.rate_hz.to_string(),
            ]);
        }
        procs.push(spawn(
            &options.exe,
            "logger",
            None,
            &logger_args,
            &options.out,
        )?);
    }
    let mut plant_args = vec![
        "plant".to_string(),
        options.config.clone(),
        "--mode".into(),
        mode.name().into(),
        "--result".into(),
        plant_report.display().to_string(),
    ];
    if options.log {
        plant_args.push("--wait-logger".into());
    }
    if let Some(plan) = &options.plan {
        plant_args.push("--plan".into());
        plant_args.push(plan.display().to_string());
    }
    procs.push(spawn(
        &options.exe,
        "plant",
        None,
        &plant_args,
        &options.out,
    )?);
    // Units on other hosts run there (`hilrig dyno` and `hilrig bridge --host` on each); this
    // host's bridge stands in for them.
    if let Some(host) = rig.plant_host.as_ref()
        && rig.units.iter().any(|u| rig.is_remote(u))
    {
        procs.push(spawn(
            &options.exe,
            "bridge",
            None,
            &[
                "bridge".to_string(),
                options.config.clone(),
                "--host".into(),
                host.clone(),
                "--result".into(),
                out_dir.join(BridgeReport::FILE_NAME).display().to_string(),
            ],
            &options.out,
        )?);
    }
    // Virtual units run inside the plant; remote ones on their own hosts.
    for unit in rig
        .units
        .iter()
        .filter(|u| !rig.is_remote(u) && !u.is_virtual())
    {
        let mut dyno_args = vec![
            "dyno".into(),
            options.config.clone(),
            "--unit".into(),
            unit.id.clone(),
            "--result".into(),
            out_dir
                .join(DynoReport::file_name(&unit.id))
                .display()
                .to_string(),
        ];
        for (_, spec) in options.inject.iter().filter(|(id, _)| *id == unit.id) {
            dyno_args.extend(["--inject".to_string(), spec.clone()]);
        }
        procs.push(spawn(
            &options.exe,
            "dyno",
            Some(&unit.id),
            &dyno_args,
            &options.out,
        )?);
    }
    let plant_index = procs.iter().position(|p| p.role == "plant").unwrap_or(0);
    let mut progress = progress::Progress::start(rig, mode);
    let mut plan_log = options
        .plan
        .as_ref()
        .and_then(|_| plan_log::PlanLog::start(rig));

    // Supervise.
    let mut aborted_by: Option<i32> = None;
    let mut plant_done_at: Option<Instant> = None;
    let mut term_sent_at: Option<Instant> = None;
    // With a live view, the logger's line naming its address is repeated here once.
    let mut live_log = options
        .live
        .as_ref()
        .and_then(|_| procs.iter().find(|p| p.role == "logger"))
        .map(|p| p.log.clone());
    loop {
        // Poll every child (no short-circuit): each exit must be reaped and recorded.
        let mut all_done = true;
        for p in &mut procs {
            all_done &= p.poll();
        }
        if all_done {
            hilrig_runtime::pid_record::clear_stale(&rig.name);
            break;
        }
        if let Some(log) = &live_log
            && let Some(line) = live_view_line(log)
        {
            eprintln!("hilrig: {line}");
            live_log = None;
        }
        if aborted_by.is_none()
            && let Some(signal) = shutdown::requested()
        {
            aborted_by = Some(signal);
            // The plant first: it commands every unit to its safe state and ends the log.
            procs[plant_index].signal(libc::SIGTERM);
            plant_done_at.get_or_insert(Instant::now());
        }
        if plant_done_at.is_none() && procs[plant_index].exit_code.is_some() {
            plant_done_at = Some(Instant::now());
        }
        if let Some(at) = plant_done_at {
            let grace = if aborted_by.is_some() {
                Duration::from_millis(250)
            } else {
                GRACE_AFTER_PLANT
            };
            if term_sent_at.is_none() && at.elapsed() > grace {
                for p in &mut procs {
                    p.signal(libc::SIGTERM);
                }
                term_sent_at = Some(Instant::now());
            }
        }
        if let Some(at) = term_sent_at
            && at.elapsed() > KILL_AFTER_TERM
        {
            for p in &mut procs {
                p.signal(libc::SIGKILL);
            }
        }
        if let Some(p) = &mut progress {
            p.update();
        }
        for line in plan_log
            .as_mut()
            .map(plan_log::PlanLog::lines)
            .unwrap_or_default()
        {
            match &progress {
                Some(p) => p.println(&line),
                None => eprintln!("{line}"),
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // Their IPC ports go before the domain is tidied up below.
    drop(plan_log);
    if let Some(p) = progress.take() {
        p.finish();
    }

    let ended = Ended {
        procs: &procs,
        aborted_by,
        told_to_stop: aborted_by.is_some() || term_sent_at.is_some(),
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    let recording = (options.log && mcap.exists()).then_some(mcap.as_path());
    let mut summary = ended.summary(rig, mode, &plant_report, recording);
    summary.timing.cpu_stolen_ms = stolen_at_start
        .zip(hilrig_runtime::realtime::cpu_stolen_ms())
        .map(|(start, end)| end.saturating_sub(start));
    summary::add_unit_reports(&mut summary, &out_dir, rig);
    if options.log {
        summary::add_logger_report(&mut summary, &out_dir, &mcap);
    }
    if let Err(e) = hilrig_runtime::node::remove_idle_domain() {
        eprintln!("hilrig: {e:#}");
    }
    summary.write(&options.out.join(Summary::FILE_NAME))?;
    let code = summary.outcome.exit_code();
    for p in &procs {
        if p.exit_code != Some(exit::OK) && code == exit::FAULT {
            let t = tail(&p.log, 6);
            if !t.is_empty() {
                eprintln!("--- last lines of {} ---\n{t}", p.log.display());
            }
        }
    }
    Ok((summary, code))
}
