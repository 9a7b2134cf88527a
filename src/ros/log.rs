//! The node's log: its lines go to standard error from a thread of their own, so that no
//! thread of the node ever waits on it. A launcher that keeps the node's stderr open but
//! never reads it (a `subprocess.Popen(stderr=PIPE)` nobody drains) fills the pipe, and a
//! plain `eprintln!` then blocks the thread that logs (the simulation's, at its next
//! warning) for as long as nobody reads. Here a line that finds the queue full is dropped
//! and counted instead, and the count is written when the pipe drains; a closed stderr
//! drops every line.

use std::io::Write as _;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::{Duration, Instant};

/// Lines that may wait for the writer: a few minutes of the node's warnings at their rate
/// limit (one a second per kind) or a start-up's lines many times over.
pub const QUEUE: usize = 1024;

struct Log {
    /// None when the writer thread could not be started: lines are then written in place.
    tx: Option<SyncSender<String>>,
    /// Lines queued and not yet written.
    pending: AtomicUsize,
    /// Lines dropped since the writer last said so.
    dropped: AtomicU64,
}

static LOG: OnceLock<Log> = OnceLock::new();

fn log() -> &'static Log {
    LOG.get_or_init(|| {
        let (tx, rx) = sync_channel(QUEUE);
        let tx = std::thread::Builder::new()
            .name("ribbon-log".into())
            .spawn(move || write_loop(rx))
            .ok()
            .map(|_| tx);
        Log {
            tx,
            pending: AtomicUsize::new(0),
            dropped: AtomicU64::new(0),
        }
    })
}

fn write_loop(rx: Receiver<String>) {
    for line in rx {
        let log = log();
        let dropped = log.dropped.swap(0, Ordering::SeqCst);
        let mut err = std::io::stderr().lock();
        if dropped > 0 {
            let _ = writeln!(
                err,
                "ribbon_actuator: {dropped} log lines dropped (standard error was not read)"
            );
        }
        // A line that cannot be written (a closed pipe) is dropped: never a panic.
        let _ = writeln!(err, "{line}");
        log.pending.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Logs `line`: queued for the writer, or dropped (and counted) if the queue is full.
/// Never blocks and never panics.
pub fn line(line: String) {
    let log = log();
    let Some(tx) = &log.tx else {
        let _ = writeln!(std::io::stderr(), "{line}");
        return;
    };
    log.pending.fetch_add(1, Ordering::SeqCst);
    if tx.try_send(line).is_err() {
        log.pending.fetch_sub(1, Ordering::SeqCst);
        log.dropped.fetch_add(1, Ordering::SeqCst);
    }
}

/// Waits up to `limit` for the queued lines to be written (at exit: the last lines reach a
/// reader that reads, and a stderr nobody reads does not hold the exit). Whether they were.
pub fn flush(limit: Duration) -> bool {
    let Some(log) = LOG.get() else {
        return true;
    };
    let start = Instant::now();
    while log.pending.load(Ordering::SeqCst) > 0 {
        if start.elapsed() >= limit {
            return false;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    true
}
