//! `hilrig test`: a test plan run on a whole rig, as `hilrig run` runs the rig (plant, units,
//! logger, summary), with the plan's steps driving the vehicle and its verdict added to the
//! outputs.
//!
//! The plan names its rig (`[plan] rig`, a config path relative to the plan's folder or
//! `builtin:NAME`; `--rig` overrides). Plan and rig are both checked before anything starts: a
//! bad plan exits 2 with every problem named. The exit code is the run's; a run that completed
//! on a healthy rig but whose plan failed exits [`exit::TEST_FAILED`] (5).

use super::load;
use crate::args::TestArgs;
use anyhow::{Context, Result};
use hilrig_config::Rig;
use hilrig_plan::Plan;
use hilrig_results::TestReport;
use hilrig_runtime::exit;
use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
use std::path::Path;

/// Runs the plan and prints its summary and verdict; the exit code.
pub fn run(args: TestArgs) -> Result<i32> {
    let (text, label) = match read(&args.plan) {
        Ok(t) => t,
        Err(code) => return Ok(code),
    };
    let spec = match (&args.rig, hilrig_plan::rig_of(&text, &label)) {
        (Some(rig), _) => rig.clone(),
        (None, Ok(Some(rig))) => beside_plan(&args.plan, &rig),
        (None, Ok(None)) => {
            eprintln!(
                "hilrig: {label}: [plan] names no rig: add rig = \"builtin:NAME\" (or a config \
                 path), or give --rig"
            );
            return Ok(exit::CONFIG);
        }
        (None, Err(errors)) => return Ok(plan_errors(&errors)),
    };
    let rig = match load(&spec) {
        Ok(r) => r,
        Err(code) => return Ok(code),
    };
    let plan = match hilrig_plan::compile(&text, &label, &rig) {
        Ok(p) => p,
        Err(errors) => return Ok(plan_errors(&errors)),
    };
    let options = hilrig_launcher::RunOptions {
        config: spec,
        out: args.out,
        mode: args.mode,
        log: !args.no_log,
        live: None,
        exe: std::env::current_exe()?,
        inject: Vec::new(),
        plan: Some(if args.plan.to_string_lossy().starts_with("builtin:") {
            args.plan.clone()
        } else {
            std::path::absolute(&args.plan)?
        }),
    };
    eprintln!(
        "hilrig: test plan '{}' ({} steps) on rig '{}' ({}) → {}",
        plan.name,
        plan.steps.len(),
        rig.name,
        options.mode.unwrap_or(rig.mode).name(),
        options.out.display()
    );
    let (summary, code) = hilrig_launcher::run(&rig, &options)?;
    print!("{}", summary.human());
    let verdict = summary
        .test
        .as_ref()
        .map_or("error", |t| t.verdict.as_str());
    if let Some(t) = &summary.test {
        print_checks(t);
    }
    if let Some(path) = &args.junit {
        let report = summary.test.clone().unwrap_or_else(|| TestReport {
            plan: plan.name.clone(),
            verdict: "error".to_string(),
            steps: Vec::new(),
        });
        std::fs::write(path, junit(&report, &summary.end_reason)?)
            .with_context(|| format!("cannot write the JUnit file '{}'", path.display()))?;
        println!("  junit: {}", path.display());
    }
    if let Some(t) = &summary.test {
        write_maps(&plan, &rig.name, t, &options.out)?;
    }
    println!("  test plan '{}': {verdict}", plan.name);
    println!("  summary: {}", options.out.join("summary.json").display());
    Ok(if code == exit::OK && verdict != "passed" {
        exit::TEST_FAILED
    } else {
        code
    })
}

/// Writes each `efficiency_map` step's measured maps beside the summary
/// (`efficiency-map.toml`, or `efficiency-map-step-N.toml` when the plan has several).
fn write_maps(plan: &Plan, rig: &str, t: &TestReport, out: &Path) -> Result<()> {
    let steps: Vec<usize> = (0..plan.steps.len())
        .filter(|&i| plan.steps[i].map.is_some())
        .collect();
    for &i in &steps {
        let Some(report) = t.steps.get(i) else {
            continue;
        };
        let Some(text) = hilrig_plan::map_file(&plan.name, rig, i, &plan.steps[i], &report.results)
        else {
            continue;
        };
        let name = if steps.len() == 1 {
            "efficiency-map.toml".to_string()
        } else {
            format!("efficiency-map-step-{}.toml", i + 1)
        };
        let path = out.join(name);
        std::fs::write(&path, text)
            .with_context(|| format!("cannot write the measured map '{}'", path.display()))?;
        println!("  efficiency map: {}", path.display());
    }
    Ok(())
}

/// Plan file `path` for `hilrig plant --plan`: read and checked against `rig`, or (its
/// problems printed) the exit code for a bad plan.
pub fn read_plan(path: &Path, rig: &Rig) -> Result<Plan, i32> {
    let (text, label) = read(path)?;
    hilrig_plan::compile(&text, &label, rig).map_err(|errors| plan_errors(&errors))
}

/// The plan file's text and its label, or (said why) the exit code for a file that cannot be
/// read. A file that is not text is named, never quoted.
fn read(path: &Path) -> Result<(String, String), i32> {
    let label = path.display().to_string();
    hilrig_plan::read(path)
        .map(|text| (text, label.clone()))
        .map_err(|e| {
            eprintln!(
                "hilrig: cannot read the test plan '{}': {e}",
                hilrig_config::quote::cut(&label)
            );
            exit::CONFIG
        })
}

/// A plan's `rig` resolved from the plan's folder (a `builtin:` name as it is; an absolute
/// path stays what it is).
fn beside_plan(plan: &Path, rig: &str) -> String {
    if rig.starts_with("builtin:") {
        return rig.to_string();
    }
    super::beside(plan, rig).display().to_string()
}

/// Prints a plan's problems; the exit code for a bad plan.
fn plan_errors(errors: &hilrig_config::ConfigErrors) -> i32 {
    eprintln!("hilrig: the test plan has errors:");
    for e in &errors.0 {
        eprintln!("  {e}");
    }
    exit::CONFIG
}

/// The plan's verdict as JUnit XML: a test suite named after the plan, a test case per check
/// (class: its step; a failed `fail` check is a failure with its value, bounds and step; a
/// failed `warn` check passes and says so in its output), a failure per step that timed out,
/// and an error case when the plan has no verdict of its own (`why`: how the run ended).
fn junit(t: &TestReport, why: &str) -> Result<String> {
    let mut suite = TestSuite::new(t.plan.as_str());
    for s in &t.steps {
        let class = format!("{} step {} {}", t.plan, s.index + 1, s.name);
        if s.outcome == "timed_out" {
            let mut status = TestCaseStatus::non_success(NonSuccessKind::Failure);
            status.set_message(format!(
                "step {} '{}' timed out before its condition was met",
                s.index + 1,
                s.name
            ));
            let mut case = TestCase::new(format!("{} ended", s.name), status);
            case.set_classname(class.as_str());
            suite.add_test_case(case);
        }
        for c in &s.checks {
            suite.add_test_case(check_case(c, s, &class, why));
        }
    }
    if t.verdict == "error" {
        let mut status = TestCaseStatus::non_success(NonSuccessKind::Error);
        status.set_message(format!("the plan did not run to its end: {why}"));
        suite.add_test_case(TestCase::new("plan ran to its end", status));
    }
    let mut report = Report::new(format!("hilrig test {}", t.plan));
    report.add_test_suite(suite);
    Ok(report.to_string()?)
}

/// One check as a JUnit test case of class `class`.
fn check_case(
    c: &hilrig_results::CheckReport,
    s: &hilrig_results::StepReport,
    class: &str,
    why: &str,
) -> TestCase {
    let shown = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v}"));
    let what = format!(
        "{} = {} against [{}, {}] ({} check) in step {} '{}'",
        c.name,
        shown(c.value),
        shown(c.low),
        shown(c.high),
        c.severity,
        s.index + 1,
        s.name
    );
    let status = match (c.passed, c.severity.as_str()) {
        (Some(true), _) | (Some(false), "warn") => TestCaseStatus::success(),
        (Some(false), _) => {
            let mut st = TestCaseStatus::non_success(NonSuccessKind::Failure);
            st.set_message(what.clone()).set_type("check failed");
            st
        }
        (None, _) => {
            let mut st = TestCaseStatus::non_success(NonSuccessKind::Error);
            st.set_message(format!("not decided: the run ended first ({why})"));
            st
        }
    };
    let mut case = TestCase::new(c.name.as_str(), status);
    case.set_classname(class);
    case.set_system_out(what);
    case
}

/// Each step's outcome and every check that did not pass.
fn print_checks(t: &hilrig_results::TestReport) {
    for s in &t.steps {
        let failed: Vec<String> = s
            .checks
            .iter()
            .filter(|c| c.passed != Some(true))
            .map(|c| {
                let shown = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.6}"));
                format!(
                    "{} {} = {} not in [{}, {}]",
                    c.severity,
                    c.name,
                    shown(c.value),
                    shown(c.low),
                    shown(c.high)
                )
            })
            .collect();
        println!(
            "  step {} '{}' ({}): {}, {} check(s){}",
            s.index + 1,
            s.name,
            s.kind,
            s.outcome,
            s.checks.len(),
            if failed.is_empty() {
                String::new()
            } else {
                format!(": {}", failed.join("; "))
            }
        );
    }
}
