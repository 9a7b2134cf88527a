//! Threads that work beside a control loop: the scout of the distance to the next snap
//! ([`crate::solver::map::Scout`]) and the landing past a fold
//! ([`crate::dynamics::hybrid::snap`]). On a machine with as many busy threads as cores, the
//! scheduler shares a core between them in slices of milliseconds, so a control period that
//! shares its core with a continuation running beside it takes several times its own work.
//! Beside a loop paced to the wall clock, what must not hold it runs at a lower priority:
//! the scout, whose answers are never urgent, well below ([`Priority::Idle`]); the landing,
//! which the loop takes as soon as it is ready, just below ([`Priority::Below`]). Beside a
//! loop that runs as fast as it can (the node's `fast` mode, an offline run) they keep the
//! loop's priority: there the loop always runs, and a thread far below it would starve.

/// How a background thread yields to the control loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Priority {
    /// Just below the loop (its nice value 5 more): it gets a core the loop is not using,
    /// and about a third of one it shares.
    Below,
    /// Well below (its nice value 10 more): about a tenth of a core it shares with the loop.
    Idle,
}

/// Lowers the calling thread's scheduling priority to `priority` (its nice value on Linux,
/// where the nice value is a thread's own; elsewhere nothing). It never raises one. A
/// refusal changes nothing: the thread then runs at the loop's priority, as before.
pub fn lower_priority(priority: Priority) {
    #[cfg(target_os = "linux")]
    // SAFETY: gettid, getpriority and setpriority take and return plain integers; they touch
    // no memory of this process.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        let now = libc::getpriority(libc::PRIO_PROCESS, tid);
        let nice = match priority {
            Priority::Below => now + 5,
            Priority::Idle => now + 10,
        };
        libc::setpriority(libc::PRIO_PROCESS, tid, nice.clamp(now, 19));
    }
    #[cfg(not(target_os = "linux"))]
    let _ = priority;
}

/// The real-time priority of a thread that publishes a loop's results at their time
/// ([`raise_to_realtime`]): low among real-time priorities, as ros2_control's
/// `configure_sched_fifo` suggests for a control thread (it is above every normal thread).
pub const REALTIME_PRIORITY: i32 = 10;

/// Puts the calling thread under `SCHED_FIFO` at [`REALTIME_PRIORITY`], where a thread that
/// wakes takes a core from any normal one at once (under the normal scheduler, with as many
/// busy threads as cores, it waits for its slice: milliseconds). For a thread that works
/// microseconds at a time and then sleeps. Needs the privilege (`CAP_SYS_NICE`, or an
/// `rtprio` limit); the refusal is returned, and the thread keeps its priority.
pub fn raise_to_realtime() -> Result<(), String> {
    #[cfg(target_os = "linux")]
    // SAFETY: sched_param is plain data, fully initialized; pthread_self is this thread.
    unsafe {
        let param = libc::sched_param {
            sched_priority: REALTIME_PRIORITY,
        };
        match libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) {
            0 => Ok(()),
            e => Err(std::io::Error::from_raw_os_error(e).to_string()),
        }
    }
    #[cfg(not(target_os = "linux"))]
    Err("real-time scheduling is only asked for on Linux".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The nice value of the calling thread.
    #[cfg(target_os = "linux")]
    fn nice() -> i32 {
        // SAFETY: as above.
        unsafe { libc::getpriority(libc::PRIO_PROCESS, libc::syscall(libc::SYS_gettid) as libc::id_t) }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_lowered_thread_runs_at_its_nice_value_and_the_caller_is_untouched() {
        let before = nice();
        let inside = std::thread::spawn(|| {
            lower_priority(Priority::Below);
            let below = nice();
            lower_priority(Priority::Idle);
            (below, nice())
        })
        .join()
        .unwrap();
        // Raising a nice value needs no privilege; the spawned thread starts at the caller's.
        assert_eq!(inside, ((before + 5).min(19), (before + 15).min(19)));
        assert_eq!(nice(), before, "only the calling thread is lowered");
    }
}
