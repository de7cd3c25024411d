//! The `postgrasp` command line: `cli` parses and prints, the library does the work.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    #[cfg(unix)]
    // SAFETY: first thing in main, before any thread exists. Restoring the default
    // SIGPIPE makes `postgrasp ... | head` end quietly when the reader closes, as Unix
    // tools do, instead of failing on the next write.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        // Mesa's device-select layer prints two harmless errors without XDG_RUNTIME_DIR.
        // SAFETY: first thing in main, before any thread exists.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    // SIGINT and SIGTERM remove the temporary files being written and exit 130 or 143
    #[cfg(unix)]
    if let Err(e) = postgrasp::tempfiles::clean_up_on_signals() {
        eprintln!(
            "warning: signals are not handled ({e}): an interrupted run may leave temporary files"
        );
    }
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
