//! What every subcommand shares: interruption by signals, progress bars, the thread pool and
//! output folders checked before any work.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rodbox_scenarios::RunControl;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, OnceLock};

/// The signal that interrupted this process (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// The cancel flag every [`RunControl`] of this process shares.
static CANCEL: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The process's cancel flag, with the SIGINT/SIGTERM handler installed on first use: the first
/// signal asks the running work to stop with a partial result, a second one exits at once.
pub fn cancel_flag() -> Arc<AtomicBool> {
    CANCEL
        .get_or_init(|| {
            let flag = Arc::new(AtomicBool::new(false));
            install_handler(flag.clone());
            flag
        })
        .clone()
}

#[cfg(unix)]
fn install_handler(flag: Arc<AtomicBool>) {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        eprintln!("warning: no signal handler: Ctrl-C stops at once without a partial result");
        return;
    };
    std::thread::spawn(move || {
        for sig in signals.forever() {
            if flag.swap(true, Ordering::SeqCst) {
                std::process::exit(128 + sig);
            }
            SIGNAL.store(sig, Ordering::SeqCst);
            let name = if sig == SIGINT { "Ctrl-C" } else { "SIGTERM" };
            eprintln!("\ninterrupted ({name}): finishing with a partial result (send it again to abort)");
        }
    });
}

#[cfg(not(unix))]
fn install_handler(flag: Arc<AtomicBool>) {
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        SIGNAL.store(2, Ordering::SeqCst);
        eprintln!("\ninterrupted: finishing with a partial result (Ctrl-C again to abort)");
    });
}

/// The exit code an interrupted process ends with (130 for SIGINT, 143 for SIGTERM), if any.
pub fn interrupted_exit_code() -> Option<u8> {
    let s = SIGNAL.load(Ordering::SeqCst);
    (s != 0).then(|| (128 + s) as u8)
}

/// A [`RunControl`] on the process's cancel flag, with a progress bar unless `quiet`.
pub fn progress_control(quiet: bool, label: &str) -> (RunControl, Option<ProgressBar>) {
    let mut ctl = RunControl { cancel: cancel_flag(), ..RunControl::default() };
    if quiet {
        return (ctl, None);
    }
    let pb = ProgressBar::new(1000);
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {percent:>3}% {msg} (eta {eta})")
            .expect("template")
            .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    let pb2 = pb.clone();
    ctl.progress = Some(Arc::new(move |f, phase| {
        pb2.set_position((f * 1000.0) as u64);
        pb2.set_message(phase.to_string());
    }));
    (ctl, Some(pb))
}

/// The thread count to use: `requested` (or `RAYON_NUM_THREADS`, or all cores), at most the
/// cores this machine has (more only oversubscribes them; the results do not depend on it).
pub fn thread_count(requested: Option<usize>) -> Result<usize> {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let (n, from) = match requested {
        Some(n) => (n, "--threads"),
        None => match std::env::var("RAYON_NUM_THREADS").ok().and_then(|v| v.trim().parse::<usize>().ok()) {
            Some(n) if n > 0 => (n, "RAYON_NUM_THREADS"),
            _ => (cores, ""),
        },
    };
    anyhow::ensure!(n >= 1, "--threads must be at least 1 (got {n})");
    if n > cores {
        eprintln!("warning: {from} {n} is more than the {cores} core(s) of this machine; using {cores}");
        return Ok(cores);
    }
    Ok(n)
}

/// A thread pool of [`thread_count`] threads. The command runs inside it (`install`), so the
/// engine's parallel loops start on a pool thread: started from outside, every loop of every time
/// step would be handed over to the pool and waited for, several times slower for small boxes.
pub fn thread_pool(requested: Option<usize>) -> Result<rayon::ThreadPool> {
    let n = thread_count(requested)?;
    rayon::ThreadPoolBuilder::new().num_threads(n).build().context("building the thread pool")
}

/// Creates `dir` and proves that a file can be written there, before any simulation, so that
/// a bad `--out` is refused at once rather than after the work.
pub fn prepare_out(dir: &Path) -> Result<()> {
    anyhow::ensure!(
        !dir.exists() || dir.is_dir(),
        "--out {}: is an existing file, not a folder; choose a folder",
        dir.display()
    );
    std::fs::create_dir_all(dir).with_context(|| format!("--out {}: cannot create the folder", dir.display()))?;
    let probe = dir.join(format!(".rodbox-write-probe-{}", std::process::id()));
    std::fs::write(&probe, b"probe")
        .with_context(|| format!("--out {}: cannot write into the folder", dir.display()))?;
    std::fs::remove_file(&probe)
        .with_context(|| format!("--out {}: cannot remove {}", dir.display(), probe.display()))?;
    Ok(())
}

/// Writes with `write` into `dir`; if that fails (the folder became unwritable during the run),
/// writes into a rescue folder under the system's temporary folder instead, so the work is not
/// lost, and returns the folder actually written.
pub fn write_or_rescue(dir: &Path, write: impl Fn(&Path) -> Result<()>) -> Result<std::path::PathBuf> {
    match write(dir) {
        Ok(()) => Ok(dir.to_path_buf()),
        Err(e) => {
            let name = dir.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
            let rescue = std::env::temp_dir().join(format!("rodbox-rescue-{}-{name}", std::process::id()));
            eprintln!("error: writing into {} failed: {e:#}", dir.display());
            std::fs::create_dir_all(&rescue).with_context(|| format!("creating {}", rescue.display()))?;
            write(&rescue).with_context(|| format!("writing the rescue copy into {}", rescue.display()))?;
            eprintln!("the results were written into {} instead", rescue.display());
            Ok(rescue)
        }
    }
}

/// The mark printed before every number of an interrupted run.
pub fn partial_mark(partial: bool) -> &'static str {
    if partial {
        "PARTIAL (interrupted; numbers from the samples recorded so far): "
    } else {
        ""
    }
}
