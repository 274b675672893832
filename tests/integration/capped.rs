//! Running the `ommscope` binary the way a hostile-input test needs: under a 3 GiB address-space
//! cap (RLIMIT_AS, so an unchecked allocation fails instead of swapping the machine), with no
//! standard input, killed after a deadline. Shared by the hostile-input tests.

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The address-space cap for every capped run: 3 GiB, as issue 14's "done when" states.
pub const ADDRESS_SPACE_CAP: u64 = 3 << 30;

/// What a capped run ended with.
#[derive(Debug)]
pub struct Capped {
    /// Exit code; `None` when killed by a signal (an abort on allocation, or the deadline).
    pub code: Option<i32>,
    /// Whether the deadline killed it.
    pub timed_out: bool,
    /// Standard output, lossily decoded.
    pub stdout: String,
    /// Standard error, lossily decoded.
    pub stderr: String,
    /// Wall time until it ended (or was killed).
    pub elapsed: Duration,
}

impl Capped {
    /// Asserts the run ended with exit 1 and an `error:` line containing every one of `needles`
    /// (case-sensitive), within the deadline and without a panic.
    #[track_caller]
    pub fn assert_error(&self, needles: &[&str]) {
        assert!(
            !self.timed_out,
            "timed out after {:?}: {self:#?}",
            self.elapsed
        );
        assert_eq!(self.code, Some(1), "expected a clean error exit: {self:#?}");
        assert!(
            !self.stderr.contains("panicked"),
            "panicked: {}",
            self.stderr
        );
        assert!(
            self.stderr.contains("error:"),
            "no error line: {}",
            self.stderr
        );
        for n in needles {
            assert!(
                self.stderr.contains(n),
                "stderr lacks {n:?}: {}",
                self.stderr
            );
        }
    }

    /// Asserts the run succeeded within the deadline.
    #[track_caller]
    pub fn assert_success(&self) {
        assert!(
            !self.timed_out,
            "timed out after {:?}: {self:#?}",
            self.elapsed
        );
        assert_eq!(self.code, Some(0), "expected success: {self:#?}");
    }
}

/// Runs `ommscope args…` under [`ADDRESS_SPACE_CAP`], killed after `deadline`.
pub fn run_capped(args: &[&str], deadline: Duration) -> Capped {
    run_capped_in(args, deadline, None)
}

/// [`run_capped`] with a working directory.
pub fn run_capped_in(args: &[&str], deadline: Duration, dir: Option<&std::path::Path>) -> Capped {
    run_capped_with(args, deadline, dir, || Ok(()))
}

/// [`run_capped`] with a working directory and `setup`, run in the child before exec (after
/// the address cap), for extra limits such as RLIMIT_FSIZE.
pub fn run_capped_with(
    args: &[&str],
    deadline: Duration,
    dir: Option<&std::path::Path>,
    setup: impl FnMut() -> std::io::Result<()> + Send + Sync + 'static,
) -> Capped {
    run_capped_full(args, None, deadline, dir, setup)
}

/// [`run_capped`] with `stdin` as the standard input (written from another thread; a program
/// that stops reading is not an error).
pub fn run_capped_stdin(args: &[&str], stdin: &[u8], deadline: Duration) -> Capped {
    run_capped_full(args, Some(stdin.to_vec()), deadline, None, || Ok(()))
}

fn run_capped_full(
    args: &[&str],
    stdin: Option<Vec<u8>>,
    deadline: Duration,
    dir: Option<&std::path::Path>,
    mut setup: impl FnMut() -> std::io::Result<()> + Send + Sync + 'static,
) -> Capped {
    use std::io::Write;
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ommscope"));
    cmd.args(args)
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(dir) = dir {
        cmd.current_dir(dir);
    }
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            cmd.pre_exec(move || {
                let lim = libc::rlimit {
                    rlim_cur: ADDRESS_SPACE_CAP as libc::rlim_t,
                    rlim_max: ADDRESS_SPACE_CAP as libc::rlim_t,
                };
                if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                setup()
            });
        }
    }
    let start = Instant::now();
    let mut child = cmd.spawn().expect("spawning ommscope");
    let writer = stdin.map(|bytes| {
        let mut input = child.stdin.take().expect("stdin");
        std::thread::spawn(move || {
            let _ = input.write_all(&bytes);
        })
    });
    let mut out = child.stdout.take().expect("stdout");
    let mut err = child.stderr.take().expect("stderr");
    let reader_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out.read_to_end(&mut s);
        s
    });
    let reader_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let mut timed_out = false;
    let status = loop {
        if let Some(status) = child.try_wait().expect("waiting for ommscope") {
            break status;
        }
        if start.elapsed() > deadline {
            let _ = child.kill();
            timed_out = true;
            break child.wait().expect("waiting for the killed ommscope");
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let elapsed = start.elapsed();
    if let Some(w) = writer {
        let _ = w.join();
    }
    let stdout = String::from_utf8_lossy(&reader_out.join().unwrap_or_default()).into_owned();
    let stderr = String::from_utf8_lossy(&reader_err.join().unwrap_or_default()).into_owned();
    Capped {
        code: status.code(),
        timed_out,
        stdout,
        stderr,
        elapsed,
    }
}
