//! The `ommscope` binary: see `cli` for the commands.

mod cli;

fn main() -> std::process::ExitCode {
    // Rust ignores SIGPIPE, so a closed pipe (`ommscope stats … | head`) turns every later
    // `println!` into a panic. Restore the Unix default: the process ends quietly, like `cat`.
    #[cfg(unix)]
    // SAFETY: called first thing in main, before any thread exists; SIG_DFL is always valid.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    cli::main()
}
