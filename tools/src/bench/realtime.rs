//! Real-time priority for the benchmark and the processes it starts
//! (`--realtime`), as a robot's control processes run: with SCHED_FIFO the
//! latency tail is the pipeline's own, not the time-sharing scheduler's
//! on a machine busy with other work.

use crate::ToolError;

/// The SCHED_FIFO priorities Linux accepts.
pub const PRIORITIES: std::ops::RangeInclusive<i32> = 1..=99;

/// Puts the calling thread under SCHED_FIFO at `priority`. Threads it
/// creates and processes it starts from now on inherit the policy.
pub fn run_at_fifo_priority(priority: i32) -> Result<(), ToolError> {
    if !PRIORITIES.contains(&priority) {
        return Err(ToolError::Usage(format!(
            "--realtime: the priority must be 1..=99, got {priority}"
        )));
    }
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is a valid sched_param that outlives the call; pid 0
    // is the calling thread.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        let e = std::io::Error::last_os_error();
        Err(ToolError::Failed(format!(
            "--realtime {priority}: SCHED_FIFO refused ({e}); it needs root, CAP_SYS_NICE \
             or an rtprio limit (ulimit -r) of at least {priority}"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The calling thread's scheduling policy, as `sched_getscheduler` says.
    fn current_policy() -> i32 {
        // SAFETY: no pointers; pid 0 is the calling thread.
        unsafe { libc::sched_getscheduler(0) }
    }

    #[test]
    fn priorities_outside_1_to_99_are_usage_errors() {
        for bad in [0, 100, -1] {
            let e = run_at_fifo_priority(bad).unwrap_err();
            assert!(matches!(e, ToolError::Usage(_)), "{e}");
        }
        assert_ne!(current_policy(), libc::SCHED_FIFO, "nothing changed");
    }

    #[test]
    fn a_granted_priority_is_the_threads_policy_from_then_on() {
        // On a thread of its own: the test harness's threads stay as they are.
        let outcome = std::thread::spawn(|| run_at_fifo_priority(1).map(|()| current_policy()))
            .join()
            .unwrap();
        match outcome {
            Ok(policy) => assert_eq!(policy, libc::SCHED_FIFO),
            // Not root and no CAP_SYS_NICE: the refusal says what it needs.
            Err(e) => assert!(e.to_string().contains("CAP_SYS_NICE"), "{e}"),
        }
    }
}
