//! The processes a command starts (`kestrel demo`'s U0 replicas and workers), stopped together:
//! each is asked to stop with SIGTERM, as a service manager would, given a few seconds to finish
//! (U0 closes its database, a worker its sessions), and killed if it does not.

use std::time::Duration;

use tokio::process::Child;

/// How long a child gets to stop after SIGTERM before it is killed.
const GRACE: Duration = Duration::from_secs(5);

/// Processes to stop together, in the order they were started.
#[derive(Default)]
pub(crate) struct Children {
    /// The running children.
    running: Vec<Child>,
}

impl Children {
    /// Adds a started process.
    pub(crate) fn push(&mut self, child: Child) {
        self.running.push(child);
    }

    /// Stops the processes started after the first `keep`, the last first.
    pub(crate) async fn stop_after(&mut self, keep: usize) {
        while self.running.len() > keep {
            if let Some(child) = self.running.pop() {
                stop(child).await;
            }
        }
    }

    /// Stops every process, the last started first, and waits for each.
    pub(crate) async fn stop(mut self) {
        self.stop_after(0).await;
    }
}

/// SIGTERM, a grace period, then SIGKILL; waits for the process either way.
async fn stop(mut child: Child) {
    #[cfg(unix)]
    if let Some(pid) = child.id().and_then(|p| i32::try_from(p).ok()) {
        use nix::sys::signal::{Signal, kill};
        use nix::unistd::Pid;
        if kill(Pid::from_raw(pid), Signal::SIGTERM).is_ok() && tokio::time::timeout(GRACE, child.wait()).await.is_ok()
        {
            return;
        }
    }
    let _ = child.kill().await;
}
