//! Every command in README.md runs as written: a newcomer follows the README literally.
//!
//! The test reads README.md and takes every `cargo …` and `hilrig …` line of its code blocks
//! (an indented line that starts with `[` or `--` continues the one above) and every inline
//! code span that starts with `cargo ` or `hilrig ` (after any `NAME=value` environment
//! settings). It starts no rig; it checks, for each:
//!
//! - **`hilrig` lines** against the built binary's parser. The subcommand exists; every flag is
//!   one the subcommand takes (listed in its `--help`, or — for the hidden test flags —
//!   accepted by the parser, which `hilrig SUB --FLAG --help` shows without running anything).
//!   A line without placeholders (no `CONFIG`, `[…]`, `a|b`, `…`) is parsed whole, values and
//!   positionals included, by running it with `--help` appended: clap checks every argument
//!   before it reaches `--help`, then prints help instead of running. Every config it names
//!   (`builtin:NAME`, or a file in the repository) passes `hilrig check`.
//! - **`cargo` lines** against cargo's syntax and this workspace (`cargo metadata`): known
//!   subcommand and options; `-p` names a workspace package; `--test` and `--bench` name targets
//!   of that package; `--path` is a package folder; at most one test filter before `--`; a
//!   filter for this integration binary matches at least one of its tests (listed by running
//!   this binary with `--list`); what follows `cargo run --release --` is a `hilrig` line.
//!
//! Cheap: a few dozen `--help` runs of the binary and one `cargo metadata --no-deps`.

use crate::harness::hilrig_exe;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::process::{Command, Output};

/// One command found in the README, with the line it starts on.
#[derive(Debug)]
struct Found {
    line: usize,
    text: String,
}

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn every_readme_command_parses() {
    let readme = std::fs::read_to_string(repo_root().join("README.md")).expect("README.md");
    let found = commands(&readme);
    assert!(
        found.iter().any(|f| f.text.starts_with("cargo "))
            && found.iter().any(|f| f.text.starts_with("hilrig ")),
        "the README test found no commands: {found:?}"
    );
    let mut checker = Checker::default();
    let mut problems = Vec::new();
    for f in &found {
        let result = if f.text.starts_with("cargo ") {
            checker.cargo(&f.text)
        } else {
            checker.hilrig(&f.text)
        };
        if let Err(why) = result {
            problems.push(format!("README.md:{}: `{}`: {why}", f.line, f.text));
        }
    }
    assert!(
        problems.is_empty(),
        "{} README command(s) would not run as written:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

/// The `cargo …` and `hilrig …` commands of `readme`, in order.
fn commands(readme: &str) -> Vec<Found> {
    let mut found: Vec<Found> = Vec::new();
    let mut in_block = false;
    // In a code block: whether the line above was a command (or continued one).
    let mut continuable = false;
    let mut paragraph: Vec<(usize, &str)> = Vec::new();
    for (index, line) in readme.lines().enumerate() {
        let number = index + 1;
        if line.trim_start().starts_with("```") {
            spans(&paragraph, &mut found);
            paragraph.clear();
            in_block = !in_block;
            continuable = false;
            continue;
        }
        if in_block {
            let code = strip_comment(line).trim();
            let continues =
                line.starts_with(' ') && (code.starts_with('[') || code.starts_with("--"));
            if continuable && continues {
                let last = found.last_mut().expect("a command above");
                last.text.push(' ');
                last.text
                    .push_str(&code.split_whitespace().collect::<Vec<_>>().join(" "));
                continue;
            }
            continuable = false;
            if let Some(command) = command_of(code) {
                found.push(Found {
                    line: number,
                    text: command,
                });
                continuable = true;
            }
        } else if line.trim().is_empty() {
            spans(&paragraph, &mut found);
            paragraph.clear();
        } else {
            paragraph.push((number, line));
        }
    }
    spans(&paragraph, &mut found);
    found
}

/// A code block's line without its trailing `# comment`.
fn strip_comment(line: &str) -> &str {
    match line.find(" #") {
        Some(at) => &line[..at],
        None => line,
    }
}

/// The command in `text` if it is one: `cargo …` or `hilrig …`, after any `NAME=value`
/// environment settings, with whitespace collapsed.
fn command_of(text: &str) -> Option<String> {
    let words: Vec<&str> = text
        .split_whitespace()
        .skip_while(|w| {
            w.split_once('=').is_some_and(|(name, _)| {
                !name.is_empty() && name.chars().all(|c| c.is_ascii_uppercase() || c == '_')
            })
        })
        .collect();
    match words.first() {
        Some(&"cargo") | Some(&"hilrig") if words.len() > 1 => Some(words.join(" ")),
        _ => None,
    }
}

/// The inline code spans of one paragraph (its lines joined) that are commands.
fn spans(paragraph: &[(usize, &str)], found: &mut Vec<Found>) {
    let Some(&(first, _)) = paragraph.first() else {
        return;
    };
    let text: String = paragraph
        .iter()
        .map(|(_, l)| *l)
        .collect::<Vec<_>>()
        .join("\n");
    let mut rest = text.as_str();
    let mut offset = 0;
    while let Some(open) = rest.find('`') {
        let after = &rest[open + 1..];
        let Some(close) = after.find('`') else { break };
        let span = &after[..close];
        let line = first + text[..offset + open].matches('\n').count();
        if let Some(command) = command_of(span) {
            found.push(Found {
                line,
                text: command,
            });
        }
        let consumed = open + 1 + close + 1;
        offset += consumed;
        rest = &rest[consumed..];
    }
}

/// A word that stands for a value the reader supplies: `CONFIG`, `RUN.mcap`, `IP:PORT`,
/// `KIND@TICK[+COUNT]`, alternatives `a|b`, `A,B,…`.
fn is_placeholder(word: &str) -> bool {
    if word.contains(['[', ']', '|', '…']) {
        return true;
    }
    let stem = word.split('.').next().unwrap_or(word);
    stem.chars().any(|c| c.is_ascii_uppercase()) && !stem.chars().any(|c| c.is_ascii_lowercase())
}

/// The flag a word names (`--out`, `--mode` of `--mode=x`), without brackets.
fn flag_of(word: &str) -> Option<&str> {
    let bare = word.trim_start_matches('[').trim_end_matches(']');
    let name = bare.split('=').next().unwrap_or(bare);
    (name.starts_with('-') && name.len() > 1 && name != "--").then_some(name)
}

/// A workspace package's test and bench target names.
#[derive(Clone, Debug, Default)]
struct Targets {
    tests: Vec<String>,
    benches: Vec<String>,
}

/// What the checks learn once and reuse.
#[derive(Default)]
struct Checker {
    /// `hilrig SUB --help` output per subcommand (`None`: no such subcommand).
    help: BTreeMap<String, Option<String>>,
    /// Configs `hilrig check` has passed.
    configs_ok: BTreeSet<String>,
    /// The workspace's packages by name.
    packages: Option<BTreeMap<String, Targets>>,
    /// This integration binary's test names.
    tests: Option<Vec<String>>,
}

impl Checker {
    fn hilrig(&mut self, text: &str) -> Result<(), String> {
        let words: Vec<&str> = text.split_whitespace().skip(1).collect();
        let Some(&sub) = words.first() else {
            return Err("no subcommand".into());
        };
        let Some(help) = self.help_of(sub) else {
            return Err(format!("`hilrig {sub}` is not a subcommand"));
        };
        for word in &words[1..] {
            let Some(flag) = flag_of(word) else { continue };
            if !mentions_flag(&help, flag) && !parser_knows(sub, flag) {
                return Err(format!("`hilrig {sub}` has no flag {flag}"));
            }
        }
        if words.iter().any(|w| is_placeholder(w)) {
            return Ok(());
        }
        let out = hilrig_output(words.iter().copied().chain(["--help"]));
        if !out.status.success() {
            return Err(format!("the parser refuses it: {}", stderr_of(&out)));
        }
        if ["run", "plant", "dyno", "bridge", "check", "identify"].contains(&sub)
            && let Some(config) = words.get(1).filter(|w| !w.starts_with('-'))
        {
            self.config_passes(config)?;
        }
        Ok(())
    }

    /// `hilrig SUB --help`, once per subcommand.
    fn help_of(&mut self, sub: &str) -> Option<String> {
        self.help
            .entry(sub.to_string())
            .or_insert_with(|| {
                let out = hilrig_output([sub, "--help"]);
                out.status
                    .success()
                    .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
            })
            .clone()
    }

    /// `hilrig check CONFIG` passes for a built-in or a file of the repository; any other name
    /// (`rig.toml` in an example) is the reader's own file.
    fn config_passes(&mut self, config: &str) -> Result<(), String> {
        let is_file = repo_root().join(config).is_file();
        if !(config.starts_with("builtin:") || is_file) || self.configs_ok.contains(config) {
            return Ok(());
        }
        let path = if is_file {
            repo_root().join(config).display().to_string()
        } else {
            config.to_string()
        };
        let out = hilrig_output(["check", path.as_str()]);
        if !out.status.success() {
            return Err(format!(
                "`hilrig check {config}` fails: {}",
                stderr_of(&out)
            ));
        }
        self.configs_ok.insert(config.to_string());
        Ok(())
    }

    fn cargo(&mut self, text: &str) -> Result<(), String> {
        let line = CargoLine::parse(text)?;
        let package = match line.value("-p") {
            Some(p) => p,
            // `--workspace --test NAME` builds NAME of whichever package has it.
            None if line.workspace => "the workspace",
            None => "hilrig",
        };
        let Some(Targets { tests, benches }) = self.targets_of(package) else {
            return Err(format!("no workspace package {package}"));
        };
        if let Some(t) = line.value("--test")
            && !tests.iter().any(|x| x == t)
        {
            return Err(format!(
                "package {package} has no test target {t} (it has {tests:?})"
            ));
        }
        if let Some(b) = line.value("--bench")
            && !benches.iter().any(|x| x == b)
        {
            return Err(format!(
                "package {package} has no bench {b} (it has {benches:?})"
            ));
        }
        if let Some(p) = line.value("--path")
            && !repo_root().join(p).join("Cargo.toml").is_file()
        {
            return Err(format!("--path {p} is not a package folder"));
        }
        let this_binary = package == "hilrig" && line.value("--test") == Some("integration");
        if this_binary
            && let Some(filter) = line.filter
            && !self.tests().iter().any(|t| t.contains(filter))
        {
            return Err(format!(
                "the filter {filter} matches no test of the integration binary"
            ));
        }
        match (line.sub, line.after.as_deref()) {
            ("run", Some(rest)) => {
                let words = std::iter::once("hilrig").chain(rest.iter().copied());
                self.hilrig(&words.collect::<Vec<_>>().join(" "))
            }
            ("test" | "bench", Some(rest)) => libtest_args(rest),
            (sub, Some(_)) => Err(format!("`cargo {sub}` passes nothing after `--` here")),
            (_, None) => Ok(()),
        }
    }

    /// The test and bench targets of `package`, or of every package for "the workspace".
    fn targets_of(&mut self, package: &str) -> Option<Targets> {
        let packages = self.packages();
        if package != "the workspace" {
            return packages.get(package).cloned();
        }
        let mut all = Targets::default();
        for t in packages.values() {
            all.tests.extend(t.tests.iter().cloned());
            all.benches.extend(t.benches.iter().cloned());
        }
        Some(all)
    }

    /// `cargo metadata --no-deps`, once: every workspace package with its test and bench targets.
    fn packages(&mut self) -> &BTreeMap<String, Targets> {
        self.packages.get_or_insert_with(|| {
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let out = Command::new(cargo)
                .args([
                    "metadata",
                    "--format-version",
                    "1",
                    "--no-deps",
                    "--offline",
                ])
                .current_dir(repo_root())
                .output()
                .expect("cargo metadata runs");
            assert!(out.status.success(), "cargo metadata: {}", stderr_of(&out));
            let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata");
            let mut packages = BTreeMap::new();
            for p in meta["packages"].as_array().expect("packages") {
                let targets = |kind: &str| -> Vec<String> {
                    p["targets"]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .filter(|t| {
                            t["kind"]
                                .as_array()
                                .is_some_and(|k| k.iter().any(|k| k == kind))
                        })
                        .filter_map(|t| t["name"].as_str().map(str::to_string))
                        .collect()
                };
                let name = p["name"].as_str().expect("name").to_string();
                let tests = targets("test");
                let benches = targets("bench");
                packages.insert(name, Targets { tests, benches });
            }
            packages
        })
    }

    /// This binary's tests (`--list`), once.
    fn tests(&mut self) -> &[String] {
        self.tests.get_or_insert_with(|| {
            let exe = std::env::current_exe().expect("this test binary");
            let out = Command::new(exe)
                .args(["--list", "--format", "terse"])
                .output()
                .expect("the test binary lists its tests");
            String::from_utf8_lossy(&out.stdout)
                .lines()
                .filter_map(|l| l.strip_suffix(": test").map(str::to_string))
                .collect()
        })
    }
}

/// A `cargo …` line split the way cargo reads it.
struct CargoLine<'a> {
    sub: &'a str,
    /// `--workspace`: every package's targets are candidates.
    workspace: bool,
    /// Options with a value (`-p` for `--package` too).
    values: Vec<(&'a str, &'a str)>,
    /// The test or bench filter before `--`, if any.
    filter: Option<&'a str>,
    /// What follows `--`.
    after: Option<Vec<&'a str>>,
}

impl<'a> CargoLine<'a> {
    /// Refuses an unknown subcommand or option, an option without its value, and more
    /// positional arguments than the subcommand takes (cargo test and bench: one filter).
    fn parse(text: &'a str) -> Result<CargoLine<'a>, String> {
        let words: Vec<&str> = text.split_whitespace().skip(1).collect();
        let Some((&sub, args)) = words.split_first() else {
            return Err("no cargo subcommand".into());
        };
        let Some((with_value, without)) = cargo_options(sub) else {
            return Err(format!(
                "`cargo {sub}` is not a subcommand this README should use"
            ));
        };
        let (before, after) = match args.iter().position(|w| *w == "--") {
            Some(at) => (&args[..at], Some(args[at + 1..].to_vec())),
            None => (args, None),
        };
        let mut line = CargoLine {
            sub,
            workspace: before.contains(&"--workspace"),
            values: Vec::new(),
            filter: None,
            after,
        };
        let mut words = before.iter();
        while let Some(&w) = words.next() {
            if with_value.contains(&w) {
                let value = words.next().ok_or_else(|| format!("{w} needs a value"))?;
                line.values
                    .push((if w == "--package" { "-p" } else { w }, value));
            } else if w.starts_with('-') {
                if !without.contains(&w) {
                    return Err(format!("`cargo {sub}` does not take {w} here"));
                }
            } else if line.filter.is_none() && ["test", "bench"].contains(&sub) {
                line.filter = Some(w);
            } else {
                return Err(format!(
                    "`cargo {sub}` takes {} before `--`; {w} is one too many",
                    if ["test", "bench"].contains(&sub) {
                        "one filter at most"
                    } else {
                        "no positional argument"
                    }
                ));
            }
        }
        Ok(line)
    }

    fn value(&self, option: &str) -> Option<&'a str> {
        self.values
            .iter()
            .find(|(o, _)| *o == option)
            .map(|(_, v)| *v)
    }
}

/// The options of a cargo subcommand this README may use: (those with a value, those without).
fn cargo_options(sub: &str) -> Option<(&'static [&'static str], &'static [&'static str])> {
    let package: &'static [&'static str] = &["-p", "--package", "--features"];
    Some(match sub {
        "test" => (
            &["-p", "--package", "--features", "--test", "--bench"],
            &[
                "--workspace",
                "--release",
                "--all-targets",
                "--lib",
                "--doc",
                "--no-run",
            ],
        ),
        "bench" => (
            &["-p", "--package", "--features", "--bench"],
            &["--workspace"],
        ),
        "run" => (&["-p", "--package", "--features", "--bin"], &["--release"]),
        "build" => (package, &["--release", "--workspace", "--all-targets"]),
        "install" => (
            &["--path", "--features", "--root"],
            &["--locked", "--force"],
        ),
        "fmt" => (&[], &["--all"]),
        "clippy" => (package, &["--workspace", "--all-targets"]),
        _ => return None,
    })
}

/// What may follow `--` of `cargo test` or `cargo bench`: libtest's own options and filters.
fn libtest_args(rest: &[&str]) -> Result<(), String> {
    let known = [
        "--nocapture",
        "--show-output",
        "--list",
        "--ignored",
        "--include-ignored",
        "--exact",
        "--quiet",
        "--test-threads",
    ];
    match rest
        .iter()
        .find(|w| w.starts_with('-') && !known.contains(w))
    {
        Some(w) => Err(format!("the test harness has no option {w}")),
        None => Ok(()),
    }
}

/// Whether `help` lists `flag` as a word of its own.
fn mentions_flag(help: &str, flag: &str) -> bool {
    help.match_indices(flag).any(|(at, _)| {
        let before = help[..at].chars().next_back();
        let next = help[at + flag.len()..].chars().next();
        !before.is_some_and(|c| c.is_alphanumeric() || c == '-')
            && !next.is_some_and(|c| c.is_alphanumeric() || c == '-' || c == '_')
    })
}

/// A flag the help does not list (a hidden one) is still known when the parser, given it and
/// then `--help`, does not call it unexpected: it either wants the flag's value or prints help.
fn parser_knows(sub: &str, flag: &str) -> bool {
    let out = hilrig_output([sub, flag, "--help"]);
    !String::from_utf8_lossy(&out.stderr).contains("unexpected argument")
}

fn hilrig_output<'a>(args: impl IntoIterator<Item = &'a str>) -> Output {
    Command::new(hilrig_exe())
        .args(args)
        .current_dir(repo_root())
        .env("HILRIG_IPC_PREFIX", "hilrig_readme_test_")
        .output()
        .expect("hilrig runs")
}

fn stderr_of(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).trim().to_string()
}

#[test]
fn the_extraction_finds_block_lines_continuations_and_spans() {
    let text = "Run `cargo test --test\nintegration energy -- --nocapture` and\n`FOO_BAR=1 cargo bench --bench x`.\n\n```sh\nhilrig run [CONFIG]   # comment\n        [--live]\ncargo run --release\n```\n`hilrig` alone, `hilrig/<rig>/x`.\n";
    let found: Vec<(usize, String)> = commands(text)
        .into_iter()
        .map(|f| (f.line, f.text))
        .collect();
    assert_eq!(
        found,
        vec![
            (
                1,
                "cargo test --test integration energy -- --nocapture".to_string()
            ),
            (3, "cargo bench --bench x".to_string()),
            (6, "hilrig run [CONFIG] [--live]".to_string()),
            (8, "cargo run --release".to_string()),
        ]
    );
    assert!(is_placeholder("RUN.mcap") && is_placeholder("[--out") && is_placeholder("N"));
    assert!(!is_placeholder("builtin:awd-car") && !is_placeholder("runs/latest/run.mcap"));
    assert_eq!(flag_of("[--live-addr"), Some("--live-addr"));
    assert!(mentions_flag("  --out <OUT>\n", "--out") && !mentions_flag("--outer", "--out"));
}
