//! `hilrig`: one command that starts any role of a hardware-in-the-loop rig.
//!
//! `hilrig run` starts a whole rig on this machine; `hilrig plant`, `hilrig dyno --unit ID` and
//! `hilrig log` start one process each, as an operator does on a real rig where each stand's
//! process runs beside its machines. Every role loads the same config file.
//! `hilrig export` and `hilrig report` turn a recording into CSV files and an HTML page
//! (the `hilrig-report` crate).
//!
//! Exit codes: 0 completed, 1 fault, 2 bad usage or config (nothing started; also a bad
//! `HILRIG_IPC_PREFIX` or a run directory that is not this user's alone), 3 stopped by a
//! signal, 4 internal error; an error that is a [`exit::Failure`] exits with its own code.
//!
//! This file only parses the command line ([`args`]), hands the subcommand to its file under
//! [`cmd`], and turns what came back into the exit code; each subcommand's work reads on its own.

mod args;
mod cmd;

use args::Cmd;
use hilrig_runtime::exit;

/// Every allocation is counted: the plant and the dyno report how many happened on their
/// hard-timed paths (the tests require none).
#[global_allocator]
static ALLOCATOR: hilrig_runtime::alloc::Counting = hilrig_runtime::alloc::Counting;

/// Exits on a command line clap refused, with clap's message and the input it quotes cut
/// (a 20 MB argument is not echoed whole); `--help` and `--version` print as clap prints them.
fn usage_error(e: clap::Error) -> ! {
    if !e.use_stderr() {
        e.exit()
    }
    let text = e.render().to_string();
    eprint!("{}", hilrig_config::quote::cut_quoted(&text));
    std::process::exit(e.exit_code())
}

fn main() {
    let command = args::parse_only(std::env::args_os())
        .unwrap_or_else(|e| usage_error(e))
        .command_or_run();
    // `run` cleans up after its children itself; `check` never touches shared memory.
    let single_ipc_process = matches!(
        command,
        Cmd::Plant(_)
            | Cmd::Dyno(_)
            | Cmd::Bridge(_)
            | Cmd::Log(_)
            | Cmd::Stop(_)
            | Cmd::Start(_)
            | Cmd::Set(_)
    );
    // A bad prefix or a run directory that is not this user's alone: nothing starts.
    if (single_ipc_process || matches!(command, Cmd::Run(_)))
        && let Err(e) = hilrig_runtime::node::check_setup()
    {
        eprintln!("hilrig: {e}");
        std::process::exit(exit::CONFIG);
    }
    let code = match cmd::run(command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hilrig: {e:#}");
            exit::code_of(e.as_ref())
        }
    };
    // The last process of a prefix to leave removes iceoryx2's per-prefix node counter, so
    // processes started by hand leave no shared memory behind either.
    if single_ipc_process && let Err(e) = hilrig_runtime::node::remove_idle_domain() {
        eprintln!("hilrig: {e:#}");
    }
    std::process::exit(code);
}
